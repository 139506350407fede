#include "ingest/synth_episodes.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "base/file.h"
#include "ingest/ingest.h"
#include "nav/motion.h"
#include "tests/test_util.h"

namespace agnav::ingest {
namespace {

using Json = nlohmann::json;

TEST(SynthEpisodesTest, EpisodesAreValidR2rCeAndFollowTheirGroundTruth) {
  testing::TempDir dir;
  SynthOptions o;
  o.out_dir = dir.path();
  o.scenes = 2;
  o.episodes = 12;
  o.seed = 3;
  auto out = WriteSynthDataset(o);
  ASSERT_OK_R(out);
  ASSERT_EQ(out->episodes, 12);
  // They go through the real ingest path, every check included.
  auto ds = store::Dataset::Open(dir / "ds", true);
  for (const auto& s : out->scenes) {
    SceneIngestRequest req;
    req.files = {s.glb_path};
    req.scene_id = s.scene_id;
    ASSERT_OK_R(IngestScene(ds->get(), req));
  }
  auto r = IngestEpisodes(ds->get(), out->episodes_path, out->gt_path, "val");
  ASSERT_OK_R(r);
  EXPECT_EQ(r->episodes, 12);
  EXPECT_EQ(r->gt_matched, 12);
  EXPECT_TRUE(r->warnings.empty());
  EXPECT_EQ(r->scenes.at("synth_000"), 6);
  EXPECT_TRUE(r->scenes_not_ingested.empty());

  auto eps = (*ds)->LoadEpisodes("val");
  ASSERT_OK_R(eps);
  for (const store::Episode& e : *eps) {
    ASSERT_TRUE(e.geodesic_distance.has_value());
    EXPECT_GE(*e.geodesic_distance, 4.0);
    EXPECT_LE(*e.geodesic_distance, 18.0);
    EXPECT_GE(e.reference_path.size(), 3u);  // start, at least one door, goal
    EXPECT_GT(e.instruction_text.size(), 30u);
    bool says_where_to_stop = e.instruction_text.find("Stop ") != std::string::npos ||
                              e.instruction_text.find("Wait ") != std::string::npos;
    EXPECT_TRUE(says_where_to_stop) << e.instruction_text;
    // Replaying the gt actions on the dataset's own navmesh reproduces the gt
    // locations exactly and ends within the follower's 0.5 m of the goal.
    auto pack = (*ds)->LoadScene(e.scene_id);
    auto mesh = nav::LoadNavMesh(*pack, e.scene_id);
    ASSERT_OK_R(mesh);
    auto q = nav::NavQuery::Create(**mesh);
    nav::AgentState s{e.start_position, nav::YawFromQuaternion(e.start_rotation)};
    size_t k = 0;
    for (int a : e.gt_actions) {
      auto step = nav::Apply(**q, static_cast<nav::Action>(a), &s);
      if (!step) continue;
      ++k;
      ASSERT_LT(k, e.gt_locations.size());
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(step->position[c], e.gt_locations[k][c], 1e-6);
    }
    EXPECT_EQ(k + 1, e.gt_locations.size());
    nav::GeodesicPath left = (*q)->Geodesic(s.position, {e.goals[0].position});
    ASSERT_TRUE(left.reachable);
    EXPECT_LT(left.distance_m, 0.5);
  }
}

TEST(SynthEpisodesTest, SameSeedSameFiles) {
  testing::TempDir a, b;
  SynthOptions o;
  o.scenes = 1;
  o.episodes = 4;
  o.out_dir = a.path();
  ASSERT_OK_R(WriteSynthDataset(o));
  o.out_dir = b.path();
  ASSERT_OK_R(WriteSynthDataset(o));
  EXPECT_EQ(*ReadFile(a / "episodes/val.json.gz"), *ReadFile(b / "episodes/val.json.gz"));
  EXPECT_EQ(*ReadFile(a / "episodes/val_gt.json.gz"), *ReadFile(b / "episodes/val_gt.json.gz"));
}

TEST(SynthEpisodesTest, InstructionsNameRoomsTurnsSignsAndLandmarks) {
  auto apt = GenerateApartment(1, ApartmentOptions{});
  ASSERT_OK_R(apt);
  // Find a hallway -> room door with a sign in the hallway.
  int hall = 0;
  const SynthSign* sign = nullptr;
  for (const auto& s : apt->signs) {
    if (s.room == hall) sign = &s;
  }
  ASSERT_NE(sign, nullptr);
  const SynthDoor& d = apt->doors[sign->door];
  int target = d.room_a == hall ? d.room_b : d.room_a;
  int start = -1;
  for (const auto& dd : apt->doors) {
    int other = dd.room_a == hall ? dd.room_b : (dd.room_b == hall ? dd.room_a : -1);
    if (other >= 0 && other != target) start = other;
  }
  ASSERT_GE(start, 0);
  PathDescription p;
  p.start_room = start;
  p.goal_room = target;
  p.start_turn_rad = M_PI;  // facing away: "turn around"
  p.passages = {{start, hall, 0, 0.0, ""}, {hall, target, sign->door, M_PI / 2, sign->text}};
  p.landmark = "coffee_table";
  std::string text = DescribePath(*apt, p, 7);
  std::string room = apt->rooms[target].name;
  std::string lower = room;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  EXPECT_EQ(text.rfind("Turn around and ", 0), 0u) << text;
  EXPECT_NE(text.find("into the hallway"), std::string::npos) << text;
  EXPECT_NE(text.find("Turn left at the sign that says " + room + " and enter the " + lower),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("coffee table."), std::string::npos) << text;
}

}  // namespace
}  // namespace agnav::ingest
