#include "ingest/dataset_info.h"
#include "ingest/ingest.h"
#include "ingest/scene_import.h"

#include <filesystem>

#include "base/file.h"
#include "store/pack.h"
#include "store/sqlite.h"
#include "tests/test_util.h"

namespace agnav::ingest {
namespace {

namespace fs = std::filesystem;

SceneIngestRequest SimpleRoom() {
  SceneIngestRequest req;
  req.files = {testing::SharedData("scenes/habitat_simple_room/simple_room.glb")};
  req.scene_id = "simple_room";
  req.import.up = "z";
  return req;
}

TEST(IngestSceneTest, UnchangedSourceIsANoOp) {
  testing::TempDir dir;
  auto ds = store::Dataset::Open(dir / "ds", true);
  auto first = IngestScene(ds->get(), SimpleRoom());
  ASSERT_OK_R(first);
  EXPECT_FALSE(first->skipped);
  EXPECT_EQ(first->triangles, 84u);
  EXPECT_LE(first->pack_bytes, first->source_bytes);
  auto mtime = fs::last_write_time(first->pack_path);
  auto second = IngestScene(ds->get(), SimpleRoom());
  ASSERT_OK_R(second);
  EXPECT_TRUE(second->skipped);
  EXPECT_EQ(second->triangles, 84u);
  EXPECT_EQ(fs::last_write_time(first->pack_path), mtime);
  // Other options: a new ingest.
  SceneIngestRequest yup = SimpleRoom();
  yup.import.up = "y";
  auto third = IngestScene(ds->get(), yup);
  ASSERT_OK_R(third);
  EXPECT_FALSE(third->skipped);
  EXPECT_NEAR(third->bounds_max[2], 2.15, 0.01);  // not rotated: Z stays up
  // A damaged pack is rebuilt rather than trusted.
  std::string bytes = *ReadFile(first->pack_path);
  bytes[bytes.size() - 3] ^= 0x40;
  ASSERT_OK(WriteFileAtomic(first->pack_path, bytes));
  auto fourth = IngestScene(ds->get(), yup);
  ASSERT_OK_R(fourth);
  EXPECT_FALSE(fourth->skipped);
  ASSERT_OK_R(store::ReadPack(first->pack_path));
}

// Regression: IsUnchanged compared only the record's options with the
// request. A re-ingest with new options that crashed between storing the
// record and publishing the pack left the old pack under the new record,
// and the next ingest skipped it as unchanged.
TEST(IngestSceneTest, APackOfOtherOptionsUnderTheRecordIsRebuilt) {
  testing::TempDir dir;
  auto ds = store::Dataset::Open(dir / "ds", true);
  auto zup = IngestScene(ds->get(), SimpleRoom());
  ASSERT_OK_R(zup);
  fs::copy_file(zup->pack_path, dir / "z.agscene");
  SceneIngestRequest yup = SimpleRoom();
  yup.import.up = "y";
  ASSERT_OK_R(IngestScene(ds->get(), yup));
  // The crash: the record says --up y, the pack on disk is still --up z's.
  fs::copy_file(dir / "z.agscene", zup->pack_path, fs::copy_options::overwrite_existing);
  auto again = IngestScene(ds->get(), yup);
  ASSERT_OK_R(again);
  EXPECT_FALSE(again->skipped);
  EXPECT_NEAR(again->bounds_max[2], 2.15, 0.01);  // --up y's pack: Z still up
}

// The Redwood scan fragment has its floor facing -z. Regression: --up could
// not say -z, and with the climb derived in double (0 cells) the scanned,
// uneven floor baked to nothing ("no walkable surface"). Turned -z up,
// habitat-sim's pipeline bakes 2 polygons in 1 island of 1.73 m^2.
TEST(IngestSceneTest, TheRedwoodFragmentWithItsFloorUpBakesAWalkableIsland) {
  testing::TempDir dir;
  auto ds = store::Dataset::Open(dir / "ds", true);
  SceneIngestRequest req;
  req.files = {testing::SharedData("scenes/redwood_apartment_frag_115/frag_115.ply")};
  req.scene_id = "frag_115";
  req.import.up = "-z";
  auto r = IngestScene(ds->get(), req);
  ASSERT_OK_R(r);
  ASSERT_TRUE(r->has_navmesh);
  EXPECT_EQ(r->navmesh.islands, 1);
  EXPECT_EQ(r->navmesh.polygons, 2);
  EXPECT_NEAR(r->navmesh.largest_island_area_m2, 1.73, 0.01);
  // The floor is now at the bottom of the fragment: -z became +y.
  EXPECT_NEAR(r->bounds_min[1], -1.61, 0.01);
  EXPECT_NEAR(r->bounds_max[1], -0.57, 0.01);
}

TEST(SceneImportOptionsTest, EveryAxisIsAProperRotationToYUp) {
  for (const char* up : {"x", "y", "z", "+x", "+y", "+z", "-x", "-y", "-z"}) {
    const UpRotation r = UpRotationOf(up);
    const std::string a = CanonicalUp(up);
    float axis[3] = {0, 0, 0};
    axis[a.back() - 'x'] = a[0] == '-' ? -1.0f : 1.0f;
    for (int row = 0; row < 3; ++row) {
      const float v = r.m[row][0] * axis[0] + r.m[row][1] * axis[1] + r.m[row][2] * axis[2];
      EXPECT_EQ(v, row == 1 ? 1.0f : 0.0f) << up << " row " << row;
    }
    const auto& m = r.m;
    const float det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                      m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                      m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    EXPECT_EQ(det, 1.0f) << up;
  }
  SceneImportOptions o;
  o.up = "w";
  EXPECT_FALSE(o.Validate().ok());
}

// Makes every write of a scene record fail, from a second connection: the
// failure comes after the pack is written (the old test only failed before).
void InjectSceneRecordFailure(const std::string& dataset_dir) {
  auto db = store::Db::Open(dataset_dir + "/dataset.sqlite", {});
  ASSERT_OK_R(db);
  ASSERT_OK((*db)->ExecScript(
      "CREATE TRIGGER inject BEFORE INSERT ON scenes BEGIN SELECT RAISE(ABORT, 'injected'); END;"));
}

// Regression: the pack was written before its record, so a failed upsert left
// an orphan pack (and over an existing scene, a pack its record did not describe).
TEST(IngestSceneTest, FailedRecordWriteLeavesNoOrphanPack) {
  testing::TempDir dir;
  auto ds = store::Dataset::Open(dir / "ds", true);
  ASSERT_OK_R(ds);
  InjectSceneRecordFailure(dir / "ds");
  auto r = IngestScene(ds->get(), SimpleRoom());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("scene simple_room"), std::string::npos);
  EXPECT_NE(r.status().message().find("injected"), std::string::npos);
  EXPECT_FALSE(fs::exists((*ds)->PackPath("simple_room")));
  EXPECT_TRUE(fs::is_empty((*ds)->ScenesDir())) << "staged pack left behind";
}

TEST(IngestSceneTest, FailedReingestKeepsTheOldPackAndRecord) {
  testing::TempDir dir;
  auto ds = store::Dataset::Open(dir / "ds", true);
  ASSERT_OK_R(ds);
  ASSERT_OK_R(IngestScene(ds->get(), SimpleRoom()));
  std::string before = *ReadFile((*ds)->PackPath("simple_room"));
  InjectSceneRecordFailure(dir / "ds");
  SceneIngestRequest yup = SimpleRoom();
  yup.import.up = "y";
  ASSERT_FALSE(IngestScene(ds->get(), yup).ok());
  EXPECT_EQ(*ReadFile((*ds)->PackPath("simple_room")), before);
  EXPECT_EQ(std::distance(fs::directory_iterator((*ds)->ScenesDir()), fs::directory_iterator()), 1);
  // The old record still describes the old pack: an unchanged request is a no-op.
  auto again = IngestScene(ds->get(), SimpleRoom());
  ASSERT_OK_R(again);
  EXPECT_TRUE(again->skipped);
}

TEST(IngestSceneTest, FailedIngestLeavesNoPackAndNoRecord) {
  testing::TempDir dir;
  auto ds = store::Dataset::Open(dir / "ds", true);
  std::string glb = *ReadFile(testing::SharedData("scenes/habitat_simple_room/simple_room.glb"));
  ASSERT_OK(WriteFileAtomic(dir / "cut.glb", glb.substr(0, 5000)));
  SceneIngestRequest req;
  req.files = {dir / "cut.glb"};
  req.scene_id = "cut";
  auto r = IngestScene(ds->get(), req);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("scene cut: " + dir / "cut.glb"), std::string::npos)
      << r.status().message();
  EXPECT_FALSE(FileExists((*ds)->PackPath("cut")));
  EXPECT_TRUE((*ds)->ListScenes()->empty());
  EXPECT_EQ(std::distance(fs::directory_iterator((*ds)->ScenesDir()), {}), 0);
  req.scene_id = "../evil";
  EXPECT_FALSE(IngestScene(ds->get(), req).ok());
}

TEST(IngestMp3dTest, IngestsPresentScenesInParallelAndReportsMissingOnes) {
  // A fake scenes root: three of the ten scans exist (as copies of a real glb).
  testing::TempDir dir;
  std::string glb = *ReadFile(testing::SharedData("scenes/habitat_simple_room/simple_room.glb"));
  for (const char* id : {"zsNo4HB9uLZ", "QUCTc6BB5sX", "8194nk5LbLH"}) {
    ASSERT_OK(MakeDirs(dir / "root/mp3d/" + id));
    ASSERT_OK(WriteFileAtomic(dir / "root/mp3d/" + id + "/" + id + ".glb", glb));
  }
  auto ds = store::Dataset::Open(dir / "ds", true);
  Mp3dIngestRequest req;
  req.scenes_root = dir / "root";
  req.episodes_path = testing::SharedData("r2r_ce/OpenNav_R2R-CE_100_bertidx.json.gz");
  req.gt_path = testing::SharedData("r2r_ce/val_unseen_gt.json.gz");
  req.jobs = 2;
  auto r = IngestMp3d(ds->get(), req);
  ASSERT_OK_R(r);
  EXPECT_EQ(r->scenes.size(), 3u);
  EXPECT_EQ(r->missing.size(), 7u);
  EXPECT_TRUE(r->failed.empty());
  EXPECT_EQ(r->episodes.episodes, 100);
  EXPECT_EQ(r->episodes.gt_matched, 100);
  EXPECT_EQ(r->episodes.scenes_not_ingested.size(), 7u);
  for (const auto& s : r->scenes) {
    EXPECT_EQ(s.triangles, 84u);
    EXPECT_NEAR(s.bounds_max[1], 2.15, 0.01);  // MP3D path ingests Z-up
  }
  // Second run: the same sources are skipped.
  auto again = IngestMp3d(ds->get(), req);
  ASSERT_OK_R(again);
  for (const auto& s : again->scenes) EXPECT_TRUE(s.skipped) << s.scene_id;
}

}  // namespace
}  // namespace agnav::ingest

namespace agnav::ingest {
namespace {

store::Episode OneEpisode(const std::string& scene) {
  store::Episode e;
  e.split = "val";
  e.episode_id = 3;
  e.scene_id = scene;
  e.scene_path = scene + ".glb";
  e.instruction_text = "Go.";
  e.goals = {{{1, 0, 1}, 3.0}};
  e.geodesic_distance = 1.5;
  return e;
}

// The check never refuses a split: a scene whose pack cannot be read is
// named and its episodes counted as not checked; a damaged stored check is
// said for its split while the rest of the dataset is still described.
TEST(GeodesicCheckTest, AnUnreadableNavmeshOrCheckIsSaidNotFatal) {
  testing::TempDir dir;
  auto ds = store::Dataset::Open(dir / "ds", /*create=*/true);
  ASSERT_OK_R(ds);
  store::SceneRecord rec;
  rec.scene_id = "gone";
  rec.pack_file = "scenes/gone.agscene";  // never written
  rec.ingested_at = "2026-12-18T00:00:00Z";
  ASSERT_OK((*ds)->UpsertScene(rec));
  const std::vector<store::Episode> eps = {OneEpisode("gone")};
  ASSERT_OK((*ds)->ReplaceSplit("val", eps));
  auto c = CheckGeodesics(ds->get(), "val", eps);
  ASSERT_OK_R(c);
  EXPECT_EQ(c->checked, 0);
  EXPECT_EQ(c->episodes_not_checked, 1);
  ASSERT_EQ(c->scene_errors.size(), 1u);
  EXPECT_NE(c->scene_errors[0].find("gone"), std::string::npos) << c->scene_errors[0];
  auto info = DescribeDataset(ds->get());
  ASSERT_OK_R(info);
  ASSERT_EQ(info->splits.size(), 1u);
  ASSERT_TRUE(info->splits[0].check.has_value());
  EXPECT_EQ(info->splits[0].check->scene_errors, c->scene_errors);  // stored and read back
  EXPECT_EQ(info->scenes[0].navmesh_source, "unreadable");
  // A damaged stored check: that split says so, the dataset is still listed.
  ASSERT_OK((*ds)->PutSplitCheck("val", "{\"split\": 7}"));
  info = DescribeDataset(ds->get());
  ASSERT_OK_R(info);
  EXPECT_FALSE(info->splits[0].check.has_value());
  EXPECT_NE(info->splits[0].error.find("damaged"), std::string::npos) << info->splits[0].error;
  // Checking again replaces it.
  ASSERT_OK_R(RecheckSplit(ds->get(), "val"));
  info = DescribeDataset(ds->get());
  ASSERT_OK_R(info);
  EXPECT_TRUE(info->splits[0].check.has_value());
  // Replacing the split drops the check that was of its old episodes.
  ASSERT_OK((*ds)->ReplaceSplit("val", eps));
  auto stored = (*ds)->SplitCheck("val");
  ASSERT_OK_R(stored);
  EXPECT_FALSE(stored->has_value());
}

}  // namespace
}  // namespace agnav::ingest
