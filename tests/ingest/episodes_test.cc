#include "ingest/episodes.h"

#include <nlohmann/json.hpp>

#include "base/file.h"
#include "ingest/ingest.h"
#include "tests/test_util.h"

namespace agnav::ingest {
namespace {

using Json = nlohmann::json;

const std::string kEpisodes = "r2r_ce/OpenNav_R2R-CE_100_bertidx.json.gz";
const std::string kGt = "r2r_ce/val_unseen_gt.json.gz";

Json LoadShared(const std::string& rel) {
  return Json::parse(*ReadGzipFile(testing::SharedData(rel)));
}

// The real episode file without its 30k-word vocabulary (tests mutate it).
const Json& RealEpisodes() {
  static const Json kJson = [] {
    Json j = LoadShared(kEpisodes);
    j.erase("instruction_vocab");
    return j;
  }();
  return kJson;
}

std::string WriteGz(const testing::TempDir& dir, const std::string& name, const Json& j) {
  std::string path = dir / name;
  EXPECT_TRUE(WriteGzipFileAtomic(path, j.dump()).ok());
  return path;
}

TEST(EpisodesTest, The100OpenNavEpisodesIngestWithTheirGroundTruth) {
  testing::TempDir dir;
  auto ds = store::Dataset::Open(dir / "ds", true);
  ASSERT_OK_R(ds);
  auto r = IngestEpisodes(ds->get(), testing::SharedData(kEpisodes), testing::SharedData(kGt),
                          "val_unseen");
  ASSERT_OK_R(r);
  EXPECT_EQ(r->episodes, 100);
  EXPECT_EQ(r->gt_matched, 100);
  // shared/reference/r2r_format.md section 4.
  const std::map<std::string, int64_t> kPerScene = {
      {"zsNo4HB9uLZ", 20}, {"QUCTc6BB5sX", 16}, {"2azQ1b91cZZ", 14}, {"TbHJrupSAjP", 14},
      {"Z6MFQCViBuw", 11}, {"EU6Fwq7SyZv", 8},  {"X7HyMhZNoso", 7},  {"x8F5xyUWy9e", 6},
      {"oLBMNvg9in8", 3},  {"8194nk5LbLH", 1}};
  EXPECT_EQ(r->scenes, kPerScene);
  EXPECT_TRUE(r->warnings.empty());
  EXPECT_EQ(r->scenes_not_ingested.size(), 10u);

  auto eps = (*ds)->LoadEpisodes("val_unseen");
  ASSERT_OK_R(eps);
  ASSERT_EQ(eps->size(), 100u);
  const store::Episode& e = (*eps)[0];  // episode 7, the format doc's example
  EXPECT_EQ(e.episode_id, 7);
  EXPECT_EQ(e.trajectory_id, 42);
  EXPECT_EQ(e.scene_id, "x8F5xyUWy9e");
  EXPECT_EQ(e.scene_path, "mp3d/x8F5xyUWy9e/x8F5xyUWy9e.glb");
  EXPECT_EQ(e.instruction_text,
            "Go straight past the pool. Walk between the bar and chairs.  Stop when you get to the "
            "corner of the bar.  That's where you will wait. ");
  EXPECT_EQ(e.instruction_tokens.size(), 80u);
  EXPECT_EQ(e.instruction_tokens[0], 101);
  EXPECT_EQ(e.start_position[0], -0.944907009601593);
  EXPECT_EQ(e.start_rotation[1], 0.9857222714611324);
  EXPECT_EQ(e.goals.size(), 1u);
  EXPECT_EQ(e.goals[0].radius, 3.0);
  EXPECT_EQ(*e.geodesic_distance, 10.452263832092285);
  EXPECT_EQ(e.reference_path.size(), 6u);
  EXPECT_EQ(e.gt_locations.size(), 42u);
  EXPECT_EQ(e.gt_actions.size(), 61u);
  EXPECT_EQ(e.gt_actions.back(), 0);
  EXPECT_EQ(e.gt_locations[1][0], -0.8988643288612366);
  int64_t with_gt = 0;
  for (const auto& ep : *eps) with_gt += ep.has_gt;
  EXPECT_EQ(with_gt, 100);
}

// Each bad input fails with a message naming file and episode, and leaves
// the dataset exactly as it was.
class BadEpisodeFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto ds = store::Dataset::Open(dir_ / "ds", true);
    ASSERT_OK_R(ds);
    ds_ = std::move(ds).value();
    ASSERT_OK_R(IngestEpisodes(ds_.get(), testing::SharedData(kEpisodes), "", "val_unseen"));
  }
  void ExpectRefused(const std::string& path, const std::string& gt, const std::string& needle) {
    auto r = IngestEpisodes(ds_.get(), path, gt, "val_unseen");
    ASSERT_FALSE(r.ok()) << needle;
    EXPECT_NE(r.status().message().find(needle), std::string::npos) << r.status().message();
    auto eps = ds_->LoadEpisodes("val_unseen");
    ASSERT_OK_R(eps);
    EXPECT_EQ(eps->size(), 100u);  // untouched
    EXPECT_FALSE((*eps)[0].has_gt);
  }
  testing::TempDir dir_;
  std::unique_ptr<store::Dataset> ds_;
};

TEST_F(BadEpisodeFileTest, TruncatedJsonGz) {
  std::string bytes = *ReadFile(testing::SharedData(kEpisodes));
  ASSERT_OK(WriteFileAtomic(dir_ / "cut.json.gz", bytes.substr(0, bytes.size() - 1000)));
  ExpectRefused(dir_ / "cut.json.gz", "", "cut.json.gz: truncated gzip stream");
  std::string gt = *ReadFile(testing::SharedData(kGt));
  ASSERT_OK(WriteFileAtomic(dir_ / "cut_gt.json.gz", gt.substr(0, gt.size() / 2)));
  ExpectRefused(testing::SharedData(kEpisodes), dir_ / "cut_gt.json.gz",
                "cut_gt.json.gz: truncated");
}

TEST_F(BadEpisodeFileTest, InvalidJson) {
  ASSERT_OK(WriteGzipFileAtomic(dir_ / "bad.json.gz",
                                std::string("{\"episodes\": [ {\"episode_id\": 1,")));
  ExpectRefused(dir_ / "bad.json.gz", "", "bad.json.gz: invalid JSON at byte");
}

TEST_F(BadEpisodeFileTest, BadQuaternion) {
  Json j = RealEpisodes();
  j["episodes"][3]["start_rotation"] = {0, 0.9, 0, 0.9};
  ExpectRefused(
      WriteGz(dir_, "q.json.gz", j), "",
      "/episodes/3 (episode 40): 'start_rotation' is not a unit quaternion (norm 1.27279)");
}

// Regression: a NUL in a scene_id cut the error message short.
TEST_F(BadEpisodeFileTest, AControlCharacterInASceneIdIsNamedWhole) {
  Json j = RealEpisodes();
  j["episodes"][1]["scene_id"] = std::string("mp3d/ab\0cd/ab\0cd.glb", 20);
  ExpectRefused(WriteGz(dir_, "nul.json.gz", j), "",
                "scene_id 'mp3d/ab?cd/ab?cd.glb' holds a control character");
}

TEST_F(BadEpisodeFileTest, DuplicateEpisodeId) {
  Json j = RealEpisodes();
  j["episodes"][5]["episode_id"] = 7;
  ExpectRefused(WriteGz(dir_, "dup.json.gz", j), "",
                "/episodes/5: duplicate episode_id 7 (first at /episodes/0)");
}

TEST_F(BadEpisodeFileTest, SceneIdThatEscapesTheRoot) {
  Json j = RealEpisodes();
  j["episodes"][2]["scene_id"] = "mp3d/../../etc/passwd.glb";
  ExpectRefused(WriteGz(dir_, "esc.json.gz", j), "",
                "contains '..' and could escape the scenes root");
  j = RealEpisodes();
  j["episodes"][2]["scene_id"] = "/abs/X.glb";
  ExpectRefused(WriteGz(dir_, "abs.json.gz", j), "", "is an absolute path");
}

TEST_F(BadEpisodeFileTest, MissingGoalsAndMovedReferencePath) {
  Json j = RealEpisodes();
  j["episodes"][0]["goals"] = Json::array();
  ExpectRefused(WriteGz(dir_, "g.json.gz", j), "", "(episode 7): 'goals' must be a non-empty list");
  j = RealEpisodes();
  j["episodes"][1]["reference_path"][0][0] = 100.0;
  ExpectRefused(WriteGz(dir_, "rp.json.gz", j), "", "(episode 11): reference_path[0] is");
}

TEST_F(BadEpisodeFileTest, GroundTruthMissingOrBroken) {
  Json gt = LoadShared(kGt);
  Json small = Json::object();
  for (const auto& e : RealEpisodes()["episodes"]) {
    std::string id = std::to_string(e["episode_id"].get<int64_t>());
    small[id] = gt[id];
  }
  Json missing = small;
  missing.erase("1406");
  ExpectRefused(testing::SharedData(kEpisodes), WriteGz(dir_, "m_gt.json.gz", missing),
                "episode 1406: no ground-truth entry");
  Json broken = small;
  broken["7"]["forward_steps"] = 40;
  ExpectRefused(testing::SharedData(kEpisodes), WriteGz(dir_, "b_gt.json.gz", broken),
                "/7: gt forward_steps does not equal");
  Json other_split = small;
  other_split["11"]["locations"][0] = {9.0, 0.0, 9.0};
  ExpectRefused(testing::SharedData(kEpisodes), WriteGz(dir_, "o_gt.json.gz", other_split),
                "gt locations[0] is not the episode's start_position");
}

TEST(EpisodesTest, UnknownKeysAreKeptAndWarned) {
  testing::TempDir dir;
  Json j = RealEpisodes();
  j["episodes"][0]["instruction"]["language"] = "en-US";  // RxR-CE style
  j["episodes"][0]["scene_dataset"] = "mp3d";
  j["extra_top"] = 1;
  EpisodeFileReport report;
  auto eps = ParseEpisodeFiles(WriteGz(dir, "x.json.gz", j), "", "val", {}, &report);
  ASSERT_OK_R(eps);
  EXPECT_EQ(eps->size(), 100u);
  Json extra = Json::parse((*eps)[0].extra_json);
  EXPECT_EQ(extra["scene_dataset"], "mp3d");
  EXPECT_EQ(extra["instruction"]["language"], "en-US");
  ASSERT_EQ(report.warnings.size(), 3u);
  std::string all = report.warnings[0] + report.warnings[1] + report.warnings[2];
  EXPECT_NE(all.find("'extra_top'"), std::string::npos);
  EXPECT_NE(all.find("'instruction.language'"), std::string::npos);
  EXPECT_NE(all.find("'scene_dataset'"), std::string::npos);
}

TEST(EpisodesTest, SceneIdsFromPaths) {
  EXPECT_EQ(*SceneIdFromPath("mp3d/x8F5xyUWy9e/x8F5xyUWy9e.glb"), "x8F5xyUWy9e");
  EXPECT_EQ(*SceneIdFromPath("data/scene_datasets/mp3d/A/A.glb"), "A");
  EXPECT_EQ(*SceneIdFromPath("hm3d/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"), "TEEsavR23oF");
  EXPECT_EQ(*SceneIdFromPath("synth_000.glb"), "synth_000");
  EXPECT_FALSE(SceneIdFromPath("").ok());
  EXPECT_FALSE(SceneIdFromPath("a/../b.glb").ok());
  EXPECT_FALSE(SceneIdFromPath("a/b c.glb").ok());
  EXPECT_EQ(SceneRelativePath("data/scene_datasets/mp3d/A/A.glb"), "mp3d/A/A.glb");
}

}  // namespace
}  // namespace agnav::ingest
