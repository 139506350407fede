#include "store/dataset.h"

#include "tests/test_util.h"

namespace agnav::store {
namespace {

Episode MakeEpisode(int64_t id, const std::string& scene) {
  Episode e;
  e.episode_id = id;
  e.trajectory_id = id * 10;
  e.scene_id = scene;
  e.scene_path = "mp3d/" + scene + "/" + scene + ".glb";
  e.instruction_text = "Walk past the sofa.  Stop at the door. ";
  e.instruction_tokens = {101, 2175, 102, 0};
  e.start_position = {1.5, 0.046108, -2.25};
  e.start_rotation = {0, 0.9857222714611324, 0, -0.168379344177086};
  e.goals = {{{0.85917, 0.0461, -4.33975}, 3.0}};
  e.geodesic_distance = 10.452263832092285;
  e.reference_path = {e.start_position, e.goals[0].position};
  e.has_gt = true;
  e.gt_locations = {e.start_position};
  e.gt_actions = {2, 0};
  e.extra_json = R"({"language":"en-US"})";
  return e;
}

TEST(DatasetTest, EpisodesRoundTripExactly) {
  testing::TempDir dir;
  auto ds = Dataset::Open(dir.path(), true);
  ASSERT_OK_R(ds);
  std::vector<Episode> eps = {MakeEpisode(7, "A"), MakeEpisode(11, "B")};
  ASSERT_OK((*ds)->ReplaceSplit("val_unseen", eps));
  auto back = (*ds)->LoadEpisodes("val_unseen");
  ASSERT_OK_R(back);
  ASSERT_EQ(back->size(), 2u);
  const Episode& e = (*back)[0];
  EXPECT_EQ(e.episode_id, 7);
  EXPECT_EQ(e.instruction_text, eps[0].instruction_text);  // spacing kept verbatim
  EXPECT_EQ(e.start_rotation, eps[0].start_rotation);      // doubles bit-exact
  EXPECT_EQ(e.goals[0].position, eps[0].goals[0].position);
  EXPECT_EQ(*e.geodesic_distance, *eps[0].geodesic_distance);
  EXPECT_EQ(e.extra_json, eps[0].extra_json);
  EXPECT_EQ((*ds)->CountEpisodes()->at("val_unseen"), 2);
}

TEST(DatasetTest, FailedReplaceLeavesTheSplitAsItWas) {
  testing::TempDir dir;
  auto ds = Dataset::Open(dir.path(), true);
  ASSERT_OK((*ds)->ReplaceSplit("val", {MakeEpisode(1, "A")}));
  // Duplicate primary key half way through: the whole replacement rolls back.
  Status s =
      (*ds)->ReplaceSplit("val", {MakeEpisode(2, "A"), MakeEpisode(3, "A"), MakeEpisode(2, "A")});
  ASSERT_FALSE(s.ok());
  auto back = (*ds)->LoadEpisodes("val");
  ASSERT_EQ(back->size(), 1u);
  EXPECT_EQ((*back)[0].episode_id, 1);
}

TEST(DatasetTest, ScenesUpsertAndOpenWithoutCreate) {
  testing::TempDir dir;
  EXPECT_EQ(Dataset::Open(dir / "none", false).status().code(), Status::Code::kNotFound);
  auto ds = Dataset::Open(dir.path(), true);
  SceneRecord r;
  r.scene_id = "s1";
  r.pack_file = "scenes/s1.agscene";
  r.source_paths = {"/x/s1.glb"};
  r.triangles = 48;
  r.bounds_min = {-1, 0, -2};
  r.bounds_max = {1, 2.15, 2};
  ASSERT_OK((*ds)->UpsertScene(r));
  r.triangles = 84;
  ASSERT_OK((*ds)->UpsertScene(r));
  auto found = (*ds)->FindScene("s1");
  ASSERT_OK_R(found);
  ASSERT_TRUE(found->has_value());
  EXPECT_EQ((*found)->triangles, 84u);
  EXPECT_EQ((*found)->bounds_max[1], 2.15);
  EXPECT_FALSE((*(*ds)->FindScene("nope")).has_value());
  EXPECT_EQ((*ds)->ListScenes()->size(), 1u);
}

}  // namespace
}  // namespace agnav::store
