// Habitat's numbers on Habitat's data: MP3D's shipped navmeshes are what
// ingest uses, byte for byte, and ingest proves the match against the
// episodes' info.geodesic_distance.
#include <nlohmann/json.hpp>

#include <filesystem>

#include "base/file.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

using Json = nlohmann::json;
using testing::RunAgnav;
namespace fs = std::filesystem;

std::string Q(const std::string& s) { return "'" + s + "'"; }

struct SynthOutput {
  std::vector<std::string> ids, glbs;
  std::string episodes, gt;
};

SynthOutput MakeSynth(const std::string& out, int scenes, int episodes,
                      const std::string& dataset = "") {
  auto r = RunAgnav("--json synth --out " + Q(out) + " --scenes " + std::to_string(scenes) +
                    " --episodes " + std::to_string(episodes) + " --seed 5 --split val" +
                    (dataset.empty() ? "" : " --dataset " + Q(dataset)));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  Json j = Json::parse(r.out);
  SynthOutput s;
  for (const Json& scene : j["scenes"]) {
    s.ids.push_back(scene["scene_id"]);
    s.glbs.push_back(scene["glb"]);
  }
  s.episodes = j.value("episodes_file", "");
  s.gt = j.value("gt_file", "");
  return s;
}

// Writes mp3d/<id>/<id>.glb under `root` (and the .navmesh when given).
void PlaceMp3d(const std::string& root, const std::string& id, const std::string& glb,
               const std::string& navmesh_bytes) {
  const std::string dir = root + "/mp3d/" + id;
  fs::create_directories(dir);
  fs::copy_file(glb, dir + "/" + id + ".glb");
  if (!navmesh_bytes.empty())
    ASSERT_OK(WriteFileAtomic(dir + "/" + id + ".navmesh", navmesh_bytes));
}

std::string Export(const std::string& dataset, const std::string& scene, const std::string& out) {
  auto r =
      RunAgnav("nav export --dataset " + Q(dataset) + " --scene " + scene + " --out " + Q(out));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  auto bytes = ReadFile(out);
  return bytes.ok() ? *bytes : std::string();
}

TEST(HabitatParityCliTest, IngestMp3dUsesTheShippedNavmeshByteForByte) {
  testing::TempDir dir;
  SynthOutput s = MakeSynth(dir / "synth", 2, 4);
  ASSERT_EQ(s.ids.size(), 2u);
  // Scene 0's .navmesh comes from another bake (a wider agent) than
  // Habitat's defaults would give: only an import reproduces it.
  auto other = RunAgnav("ingest scene " + Q(s.glbs[0]) + " --id " + s.ids[0] +
                        " --up z --nav agent_radius_m=0.25 --dataset " + Q(dir / "other"));
  ASSERT_EQ(other.exit_code, 0) << other.err;
  const std::string shipped = Export(dir / "other", s.ids[0], dir / "shipped.navmesh");
  ASSERT_FALSE(shipped.empty());
  const std::string root = dir / "root";
  PlaceMp3d(root, s.ids[0], s.glbs[0], shipped);
  PlaceMp3d(root, s.ids[1], s.glbs[1], "");  // no .navmesh
  const std::string navmesh0 = root + "/mp3d/" + s.ids[0] + "/" + s.ids[0] + ".navmesh";

  // By default: imported where shipped; a scene without one is named, not baked.
  auto r = RunAgnav("--json ingest mp3d --scenes-root " + Q(root) + " --episodes " + Q(s.episodes) +
                    " --split val --dataset " + Q(dir / "ds"));
  ASSERT_EQ(r.exit_code, 3) << r.err;
  Json j = Json::parse(r.out);
  std::map<std::string, Json> by_id;
  for (const Json& scene : j["scenes"]) by_id[scene["scene_id"]] = scene;
  EXPECT_EQ(by_id[s.ids[0]]["navmesh_source"], "imported");
  EXPECT_EQ(by_id[s.ids[0]]["navmesh"]["file"], navmesh0);
  EXPECT_EQ(by_id[s.ids[1]]["navmesh_source"], "none");
  EXPECT_EQ(j["without_navmesh"], Json::array({s.ids[1]}));
  EXPECT_NE(r.err.find("no navmesh: scene " + s.ids[1]), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("navmesh imported from " + navmesh0), std::string::npos) << r.err;
  EXPECT_EQ(Export(dir / "ds", s.ids[0], dir / "again.navmesh"), shipped);
  // The episodes of the scene without a navmesh are counted, not checked.
  const Json& check = j["episodes"]["geodesic_check"];
  EXPECT_EQ(check["scenes_without_navmesh"], Json::array({s.ids[1]}));
  EXPECT_GT(check["episodes_not_checked"].get<int>(), 0);

  // dataset info says where each navmesh came from.
  auto info = RunAgnav("--json dataset info --dataset " + Q(dir / "ds"));
  ASSERT_EQ(info.exit_code, 0) << info.err;
  Json ij = Json::parse(info.out);
  ASSERT_EQ(ij["scenes"].size(), 2u);
  for (const Json& scene : ij["scenes"]) {
    EXPECT_EQ(scene["navmesh_source"], scene["scene_id"] == s.ids[0] ? "imported" : "none");
  }

  // --bake-missing: the shipped one still imported, the missing one baked.
  r = RunAgnav("--json ingest mp3d --scenes-root " + Q(root) + " --episodes " + Q(s.episodes) +
               " --split val --bake-missing --dataset " + Q(dir / "ds2"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = Json::parse(r.out);
  for (const Json& scene : j["scenes"]) {
    EXPECT_EQ(scene["navmesh_source"], scene["scene_id"] == s.ids[0] ? "imported" : "baked");
  }
  EXPECT_EQ(Export(dir / "ds2", s.ids[0], dir / "ds2.navmesh"), shipped);

  // --bake: every scene baked with Habitat's settings, which is not the file.
  r = RunAgnav("--json ingest mp3d --scenes-root " + Q(root) + " --episodes " + Q(s.episodes) +
               " --split val --bake --dataset " + Q(dir / "ds3"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = Json::parse(r.out);
  for (const Json& scene : j["scenes"]) EXPECT_EQ(scene["navmesh_source"], "baked");
  const std::string baked = Export(dir / "ds3", s.ids[0], dir / "ds3.navmesh");
  EXPECT_FALSE(baked.empty());
  EXPECT_NE(baked, shipped);
}

// A shipped .navmesh is outside bytes: a damaged one fails its scene by
// name (the others and the episodes are still ingested), never the process.
TEST(HabitatParityCliTest, ADamagedShippedNavmeshFailsItsSceneByName) {
  testing::TempDir dir;
  SynthOutput s = MakeSynth(dir / "synth", 2, 4);
  ASSERT_EQ(s.ids.size(), 2u);
  auto other = RunAgnav("ingest scene " + Q(s.glbs[1]) + " --id " + s.ids[1] +
                        " --up z --dataset " + Q(dir / "other"));
  ASSERT_EQ(other.exit_code, 0) << other.err;
  std::string bytes = Export(dir / "other", s.ids[1], dir / "good.navmesh");
  ASSERT_GT(bytes.size(), 200u);
  // The tile's polygon count inflated past its bytes.
  const size_t poly_count = 12 + 28 + 8 + 6 * 4;  // set header, tile header, dtMeshHeader.polyCount
  bytes[poly_count + 1] = '\x7f';
  const std::string root = dir / "root";
  PlaceMp3d(root, s.ids[0], s.glbs[0], bytes);
  PlaceMp3d(root, s.ids[1], s.glbs[1], *ReadFile(dir / "good.navmesh"));
  auto r = RunAgnav("--json ingest mp3d --scenes-root " + Q(root) + " --episodes " + Q(s.episodes) +
                    " --split val --dataset " + Q(dir / "ds"));
  EXPECT_EQ(r.exit_code, 3) << r.err;
  Json j = Json::parse(r.out);
  ASSERT_EQ(j["failed"].size(), 1u);
  const std::string why = j["failed"][0];
  EXPECT_NE(why.find(s.ids[0] + ".navmesh"), std::string::npos) << why;
  EXPECT_NE(why.find("tile 0"), std::string::npos) << why;
  ASSERT_EQ(j["scenes"].size(), 1u);
  EXPECT_EQ(j["scenes"][0]["navmesh_source"], "imported");
  EXPECT_EQ(j["episodes"]["episodes"], 4);
}

TEST(HabitatParityCliTest, IngestSceneNavmeshAutoPicksUpTheFileBeside) {
  testing::TempDir dir;
  SynthOutput s = MakeSynth(dir / "synth", 1, 0);
  ASSERT_EQ(s.ids.size(), 1u);
  auto other = RunAgnav("ingest scene " + Q(s.glbs[0]) +
                        " --id a --nav agent_radius_m=0.3 "
                        "--dataset " +
                        Q(dir / "other"));
  ASSERT_EQ(other.exit_code, 0) << other.err;
  const std::string shipped = Export(dir / "other", "a", dir / "x.navmesh");
  fs::copy_file(s.glbs[0], dir / "x.glb");
  auto r = RunAgnav("--json ingest scene " + Q(dir / "x.glb") +
                    " --id x --navmesh auto --dataset " + Q(dir / "ds"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_EQ(j["navmesh_source"], "imported");
  EXPECT_EQ(j["navmesh"]["file"], dir / "x.navmesh");
  EXPECT_EQ(Export(dir / "ds", "x", dir / "back.navmesh"), shipped);
  // Nothing beside: baked, and said so.
  fs::copy_file(s.glbs[0], dir / "y.glb");
  r = RunAgnav("--json ingest scene " + Q(dir / "y.glb") + " --id y --navmesh auto --dataset " +
               Q(dir / "ds"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = Json::parse(r.out);
  EXPECT_EQ(j["navmesh_source"], "baked");
  EXPECT_NE(j["navmesh_note"].get<std::string>().find("y.navmesh"), std::string::npos);
}

TEST(HabitatParityCliTest, IngestReportsTheAgreementWithInfoGeodesicDistance) {
  testing::TempDir dir;
  SynthOutput s = MakeSynth(dir / "synth", 2, 8, dir / "ds");
  ASSERT_FALSE(s.episodes.empty());
  // Synthetic episodes were made on these navmeshes: all of them agree.
  auto info = RunAgnav("--json dataset info --dataset " + Q(dir / "ds"));
  ASSERT_EQ(info.exit_code, 0) << info.err;
  Json ij = Json::parse(info.out);
  ASSERT_EQ(ij["splits"].size(), 1u);
  const Json& c0 = ij["splits"][0]["geodesic_check"];
  const int n = c0["episodes"];
  ASSERT_GT(n, 3);
  EXPECT_EQ(c0["checked"], n);
  EXPECT_EQ(c0["within"], n);
  EXPECT_EQ(c0["start_not_navigable"], 0);
  EXPECT_EQ(c0["goal_not_navigable"], 0);
  EXPECT_EQ(c0["different_islands"], 0);
  EXPECT_NE(info.err.find(std::to_string(n) + "/" + std::to_string(n) + " episodes within 1 cm"),
            std::string::npos)
      << info.err;

  // Three episodes' info.geodesic_distance altered: exactly those three
  // differ, the largest difference first; a warning, not a refusal.
  Json file = Json::parse(*ReadGzipFile(s.episodes));
  std::vector<int64_t> altered;
  const double by[] = {0.5, 2.0, 0.05};
  for (int k = 0; k < 3; ++k) {
    Json& e = file["episodes"][2 * k + 1];
    e["info"]["geodesic_distance"] = e["info"]["geodesic_distance"].get<double>() + by[k];
    altered.push_back(e["episode_id"].get<int64_t>());
  }
  ASSERT_OK(WriteGzipFileAtomic(dir / "altered.json.gz", file.dump()));
  auto r = RunAgnav("--json ingest episodes " + Q(dir / "altered.json.gz") + " --gt " + Q(s.gt) +
                    " --split val --replace --dataset " + Q(dir / "ds"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json c = Json::parse(r.out)["geodesic_check"];
  EXPECT_EQ(c["checked"], n);
  EXPECT_EQ(c["within"], n - 3);
  ASSERT_EQ(c["worst"].size(), 3u);
  EXPECT_EQ(c["worst"][0]["episode_id"], altered[1]);  // +2.0 m
  EXPECT_EQ(c["worst"][1]["episode_id"], altered[0]);  // +0.5 m
  EXPECT_EQ(c["worst"][2]["episode_id"], altered[2]);  // +5 cm
  EXPECT_NEAR(c["worst"][0]["file_m"].get<double>() - c["worst"][0]["agnav_m"].get<double>(), 2.0,
              1e-3);
  EXPECT_NE(r.err.find("warning: split val: " + std::to_string(n - 3) + "/" + std::to_string(n)),
            std::string::npos)
      << r.err;
  // Stored with the split, and checked again on demand.
  info = RunAgnav("--json dataset info --dataset " + Q(dir / "ds"));
  EXPECT_EQ(Json::parse(info.out)["splits"][0]["geodesic_check"]["within"], n - 3);
  auto again = RunAgnav("--json dataset check --dataset " + Q(dir / "ds") + " --split val");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(Json::parse(again.out)["within"], n - 3);
}

}  // namespace
}  // namespace agnav
