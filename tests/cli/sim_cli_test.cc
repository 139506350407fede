// The simulator commands end to end: render, nav geodesic/path/export, and
// a Habitat .navmesh round trip through ingest.
#include <nlohmann/json.hpp>

#include <cstring>

#include "base/file.h"
#include "base/png.h"
#include "store/pack.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

using Json = nlohmann::json;
using testing::RunAgnav;
using testing::SharedData;

class SimCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    auto r = RunAgnav("synth --out '" + *dir_ / "synth" +
                      "' --scenes 1 --episodes 3 --seed 9 --dataset '" + *dir_ / "ds" + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string Ds() { return *dir_ / "ds"; }
  static testing::TempDir* dir_;
};
testing::TempDir* SimCliTest::dir_ = nullptr;

// A JSON 3-vector as the "x,y,z" flag value, with `dy` added to y.
std::string Csv(const Json& v, double dy = 0) {
  return std::to_string(v[0].get<double>()) + "," + std::to_string(v[1].get<double>() + dy) + "," +
         std::to_string(v[2].get<double>());
}

// The first synthetic episode's start, "x,y,z".
std::string EpisodeStart(const std::string& synth_dir) {
  Json eps = Json::parse(*ReadGzipFile(synth_dir + "/episodes/val.json.gz"));
  return Csv(eps["episodes"][0]["start_position"]);
}

TEST_F(SimCliTest, RenderWritesRgbAnd16BitDepthPerView) {
  std::string out = *dir_ / "render";
  auto r = RunAgnav("--json render --dataset '" + Ds() + "' --scene synth_000 --pose " +
                    EpisodeStart(*dir_ / "synth") +
                    ",30 --views 4 --width 64 --height 48 --headlight --out '" + out + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Json j = Json::parse(r.out);
  ASSERT_EQ(j["views"].size(), 4u);
  for (int k = 0; k < 4; ++k) {
    std::string c = *ReadFile(out + "/view_" + std::to_string(k) + "_rgb.png");
    auto rgb = PeekPng(std::vector<uint8_t>(c.begin(), c.end()));
    ASSERT_OK_R(rgb);
    EXPECT_EQ(rgb->width, 64);
    EXPECT_EQ(rgb->height, 48);
    std::string d = *ReadFile(out + "/view_" + std::to_string(k) + "_depth.png");
    auto depth = PeekPng(std::vector<uint8_t>(d.begin(), d.end()));
    EXPECT_EQ(depth->bit_depth, 16);
    EXPECT_EQ(depth->channels, 1);
    EXPECT_TRUE(FileExists(out + "/view_" + std::to_string(k) + "_depth_preview.png"));
    EXPECT_GT(j["views"][k]["valid_depth_fraction"].get<double>(),
              0.9);  // indoors: walls within 10 m
  }
  EXPECT_EQ(j["views"][1]["yaw_offset_deg"], 90.0);
}

TEST_F(SimCliTest, PosesOffTheNavmeshAreSnappedOrRefused) {
  // 0.3 m above the floor: snapped, and said so.
  Json eps = Json::parse(*ReadGzipFile(*dir_ / "synth/episodes/val.json.gz"));
  const Json& p = eps["episodes"][0]["start_position"];
  std::string lifted = Csv(p, 0.3) + ",0";
  auto r = RunAgnav("--json render --dataset '" + Ds() +
                    "' --scene synth_000 --width 8 --height 8 --pose " + lifted + " --out '" +
                    *dir_ / "snap" + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("pose snapped 0.300 m"), std::string::npos) << r.err;
  EXPECT_NEAR(Json::parse(r.out)["snap"]["snapped_m"].get<double>(), 0.3, 1e-3);
  // 3 m up: refused with the distance.
  std::string high = Csv(p, 3.0) + ",0";
  auto bad = RunAgnav("render --dataset '" + Ds() + "' --scene synth_000 --pose " + high +
                      " --out '" + *dir_ / "bad" + "'");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("is 3.000 m from the navmesh"), std::string::npos) << bad.err;
  EXPECT_FALSE(FileExists(*dir_ / "bad/view_0_rgb.png"));
  auto unknown = RunAgnav("render --dataset '" + Ds() + "' --scene nope --pose 0,0,0,0 --out '" +
                          *dir_ / "x" + "'");
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_NE(unknown.err.find("no scene 'nope'"), std::string::npos) << unknown.err;
}

TEST_F(SimCliTest, GeodesicAndPathJson) {
  Json eps = Json::parse(*ReadGzipFile(*dir_ / "synth/episodes/val.json.gz"));
  const Json& e = eps["episodes"][0];
  auto r = RunAgnav("--json nav path --dataset '" + Ds() + "' --scene synth_000 --from " +
                    Csv(e["start_position"]) + " --to " + Csv(e["goals"][0]["position"]));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_TRUE(j["reachable"].get<bool>());
  // The episode's info.geodesic_distance was computed on the same navmesh.
  EXPECT_NEAR(j["distance_m"].get<double>(), e["info"]["geodesic_distance"].get<double>(), 1e-3);
  EXPECT_GE(j["path"].size(), 2u);
  auto bad =
      RunAgnav("nav geodesic --dataset '" + Ds() + "' --scene synth_000 --from 1,2 --to 0,0,0");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("--from '1,2': expected 3"), std::string::npos) << bad.err;
}

TEST_F(SimCliTest, HabitatNavmeshExportImportRoundTrip) {
  std::string nm = *dir_ / "synth_000.navmesh";
  auto ex =
      RunAgnav("--json nav export --dataset '" + Ds() + "' --scene synth_000 --out '" + nm + "'");
  ASSERT_EQ(ex.exit_code, 0) << ex.err;
  EXPECT_EQ(ReadFile(nm)->substr(0, 4), "TESM");
  // Re-ingest the same mesh with the exported navmesh, into another dataset.
  auto in = RunAgnav("--json ingest scene '" + *dir_ / "synth/scenes/synth_000.glb" +
                     "' --id synth_000 --navmesh '" + nm + "' --dataset '" + *dir_ / "ds2" + "'");
  ASSERT_EQ(in.exit_code, 0) << in.err;
  EXPECT_EQ(Json::parse(in.out)["navmesh"]["source"], "imported");
  Json eps = Json::parse(*ReadGzipFile(*dir_ / "synth/episodes/val.json.gz"));
  for (const Json& e : eps["episodes"]) {
    std::string args = " --scene synth_000 --from " + Csv(e["start_position"]) + " --to " +
                       Csv(e["goals"][0]["position"]);
    Json a = Json::parse(RunAgnav("--json nav geodesic --dataset '" + Ds() + "'" + args).out);
    Json b =
        Json::parse(RunAgnav("--json nav geodesic --dataset '" + *dir_ / "ds2" + "'" + args).out);
    EXPECT_EQ(a["distance_m"], b["distance_m"]);  // identical, not just close
  }
  // A garbage .navmesh is refused naming the file, and nothing is ingested.
  ASSERT_OK(WriteFileAtomic(*dir_ / "junk.navmesh", std::string(100, 'x')));
  auto junk =
      RunAgnav("ingest scene '" + *dir_ / "synth/scenes/synth_000.glb" + "' --id j --navmesh '" +
               *dir_ / "junk.navmesh" + "' --dataset '" + *dir_ / "ds3" + "'");
  EXPECT_EQ(junk.exit_code, 1);
  EXPECT_NE(junk.err.find("junk.navmesh: navmesh: bad magic"), std::string::npos) << junk.err;
  EXPECT_FALSE(FileExists(*dir_ / "ds3/scenes/j.agscene"));
}

TEST_F(SimCliTest, CorruptNavmeshSectionIsRefusedAtLoad) {
  // Copy the dataset, flip a byte inside the pack's navmesh section.
  std::string pack = *dir_ / "ds/scenes/synth_000.agscene";
  std::string bytes = *ReadFile(pack);
  uint32_t n;
  std::memcpy(&n, bytes.data() + 12, 4);
  size_t nav_offset = 0, nav_size = 0;
  for (uint32_t i = 0; i < n; ++i) {
    uint32_t type;
    std::memcpy(&type, bytes.data() + 32 + 40 * i, 4);
    if (type == static_cast<uint32_t>(store::SectionType::kNavmesh)) {
      std::memcpy(&nav_offset, bytes.data() + 32 + 40 * i + 8, 8);
      std::memcpy(&nav_size, bytes.data() + 32 + 40 * i + 16, 8);
    }
  }
  ASSERT_GT(nav_size, 0u);
  std::string copy_ds = *dir_ / "corrupt";
  ASSERT_OK(MakeDirs(copy_ds + "/scenes"));
  ASSERT_OK(WriteFileAtomic(copy_ds + "/dataset.sqlite", *ReadFile(*dir_ / "ds/dataset.sqlite")));
  bytes[nav_offset + nav_size / 2] ^= 0x10;
  ASSERT_OK(WriteFileAtomic(copy_ds + "/scenes/synth_000.agscene", bytes));
  auto r = RunAgnav("nav geodesic --dataset '" + copy_ds +
                    "' --scene synth_000 --from 1,0,1 --to 2,0,2");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("section 'navmesh': checksum mismatch"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace agnav
