#include "jobs/run.h"

#include <map>

#include <filesystem>

#include "base/file.h"
#include "ingest/ingest.h"
#include "jobs/status.h"
#include "nav/scene_nav.h"
#include "report/tables.h"
#include "store/pack.h"
#include "store/run_store.h"
#include "tests/jobs/run_fixture.h"
#include "tests/scene_builder.h"
#include "tests/test_util.h"

namespace agnav::jobs {
namespace {

// The simulator's end-to-end check: the oracle acts only through
// query_depth / move_to / stop on rendered pixels.
TEST_F(RunTest, OracleSucceedsAndRandomDoesNot) {
  auto oc = Config("oracle", "oracle");
  ASSERT_OK_R(oc);
  auto oracle = jobs::Run(*oc, false);
  ASSERT_OK_R(oracle);
  EXPECT_EQ(oracle->done, 20);
  EXPECT_EQ(oracle->failed, 0);
  EXPECT_GE(oracle->aggregate["success"].template get<double>(), 0.9) << oracle->aggregate.dump();
  EXPECT_EQ(oracle->aggregate["episodes"], 20);
  auto rc = Config("random", "random");
  ASSERT_OK_R(rc);
  auto random = jobs::Run(*rc, false);
  ASSERT_OK_R(random);
  EXPECT_LE(random->aggregate["success"].template get<double>(), 0.25) << random->aggregate.dump();
}

// jobs.parallel: auto with a policy that has no rate limits to use (here
// the random policy) runs jobs.max_parallel at a time, not one.
TEST_F(RunTest, ParallelAutoWithoutLimitsRunsMaxParallel) {
  auto c = Config("random", "auto");
  ASSERT_OK_R(c);
  c->parallel = kAutoParallel;
  c->max_parallel = 4;
  auto s = jobs::Run(*c, false);
  ASSERT_OK_R(s);
  EXPECT_EQ(s->done, 20);
  auto fixed = Config("random", "fixed");
  ASSERT_OK_R(fixed);
  auto f = jobs::Run(*fixed, false);
  ASSERT_OK_R(f);
  EXPECT_EQ(s->aggregate, f->aggregate);  // the same episodes, however many at a time
}

TEST_F(RunTest, SecondRunSkipsFinishedEpisodesAndAnotherConfigIsRefused) {
  auto c = Config("random", "again");
  ASSERT_OK_R(c);
  auto first = jobs::Run(*c, false);
  ASSERT_OK_R(first);
  auto second = jobs::Run(*c, false);
  ASSERT_OK_R(second);
  EXPECT_EQ(second->skipped, 20);
  EXPECT_EQ(second->decision_steps, 0);
  EXPECT_EQ(second->aggregate, first->aggregate);
  RunConfig other = *c;
  other.harness.sim.max_decisions = 5;
  auto refused = jobs::Run(other, false);
  ASSERT_FALSE(refused.ok());
  // The refusal names the differing key, old and new value.
  EXPECT_NE(refused.status().message().find("sim.max_decisions: 25 -> 5"), std::string::npos)
      << refused.status().message();
  EXPECT_NE(refused.status().message().find("--force-new"), std::string::npos);
  // Another episode set: named by what is new and what is gone.
  RunConfig fewer = *c;
  auto store = store::RunStore::Open(*dir_ / "again/run.sqlite", false);
  ASSERT_OK_R(store);
  auto eps = (*store)->Episodes();
  ASSERT_OK_R(eps);
  fewer.episodes = {(*eps)[0].episode_id, (*eps)[1].episode_id};
  auto other_set = jobs::Run(fewer, false);
  ASSERT_FALSE(other_set.ok());
  // (The episode list is part of the config, so its change is a config diff.)
  EXPECT_NE(other_set.status().message().find("episodes: \"all\" -> ["), std::string::npos)
      << other_set.status().message();
  // --force-new starts over: every episode runs again.
  other.force_new = true;
  auto fresh = jobs::Run(other, false);
  ASSERT_OK_R(fresh);
  EXPECT_EQ(fresh->skipped, 0);
  EXPECT_EQ(fresh->done, 20);
  other.force_new = false;
  auto again = jobs::Run(other, false);  // and resumes like any run
  ASSERT_OK_R(again);
  EXPECT_EQ(again->skipped, 20);
}

TEST_F(RunTest, UnfinishedEpisodeRestartsFromItsFirstStep) {
  auto c = Config("random", "resume");
  ASSERT_OK_R(c);
  ASSERT_OK_R(jobs::Run(*c, false));
  auto store = store::RunStore::Open(*dir_ / "resume/run.sqlite", false);
  ASSERT_OK_R(store);
  auto before = (*store)->Episodes();
  ASSERT_OK_R(before);
  const store::RunEpisode& victim = (*before)[3];
  auto steps_before = (*store)->LoadSteps(victim.episode_id);
  ASSERT_OK_R(steps_before);
  // As a crash mid-episode leaves it: running, one stale step committed.
  ASSERT_OK((*store)->BeginEpisode(victim.episode_id, victim.info));
  ASSERT_OK((*store)->CommitStep((*steps_before)[0]));
  auto again = jobs::Run(*c, false);
  ASSERT_OK_R(again);
  EXPECT_EQ(again->skipped, 19);
  auto after = (*store)->Episodes();
  ASSERT_OK_R(after);
  EXPECT_EQ((*after)[3].status, store::kEpisodeDone);
  EXPECT_EQ((*after)[3].attempts, victim.attempts + 2);
  EXPECT_EQ((*after)[3].metrics, victim.metrics);  // the simulator is deterministic
  auto steps_after = (*store)->LoadSteps(victim.episode_id);
  ASSERT_OK_R(steps_after);
  ASSERT_EQ(steps_after->size(), steps_before->size());
  for (size_t i = 0; i < steps_after->size(); ++i) {
    EXPECT_EQ((*steps_after)[i].tool_calls, (*steps_before)[i].tool_calls);
    EXPECT_EQ((*steps_after)[i].path, (*steps_before)[i].path);
  }
}

// Two shards run disjoint halves into their own files; together they are
// the unsharded run, episode for episode.
TEST_F(RunTest, TwoShardsTogetherAreTheWholeRun) {
  auto whole = Config("random", "whole");
  ASSERT_OK_R(whole);
  ASSERT_OK_R(jobs::Run(*whole, false));
  std::map<int64_t, Json> expected;
  {
    auto store = store::RunStore::Open(*dir_ / "whole/run.sqlite", false);
    ASSERT_OK_R(store);
    auto eps = (*store)->Episodes();
    ASSERT_OK_R(eps);
    for (const auto& e : *eps) expected[e.episode_id] = e.metrics;
  }
  auto sharded = Config("random", "sharded");
  ASSERT_OK_R(sharded);
  std::map<int64_t, Json> got;
  int total = 0;
  for (const char* shard : {"0/2", "1/2"}) {
    sharded->shard = shard;
    auto s = jobs::Run(*sharded, false);
    ASSERT_OK_R(s);
    EXPECT_EQ(s->shard, shard);
    total += s->episodes;
    const std::string file = *dir_ / ("sharded/shard-" + std::string(1, shard[0]) + "-of-2.sqlite");
    auto store = store::RunStore::Open(file, false);
    ASSERT_OK_R(store);
    auto eps = (*store)->Episodes();
    ASSERT_OK_R(eps);
    for (const auto& e : *eps) {
      EXPECT_TRUE(got.emplace(e.episode_id, e.metrics).second) << "episode in both shards";
    }
  }
  EXPECT_EQ(total, 20);
  EXPECT_EQ(got, expected);
  EXPECT_FALSE(FileExists(*dir_ / "sharded/run.sqlite"));
  sharded->shard = "2/2";
  EXPECT_FALSE(jobs::Run(*sharded, false).ok());
}

TEST_F(RunTest, BadConfigsNameTheKey) {
  Json root = {{"dataset", "x"}, {"run_dir", "y"}, {"sim", {{"veiws", 4}}}};
  auto bad = RunConfig::FromJson(root, "run.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("sim.veiws"), std::string::npos) << bad.status().message();
  root = {{"dataset", "x"}, {"run_dir", "y"}, {"episodes", {1, "two"}}};
  EXPECT_NE(RunConfig::FromJson(root, "run.yaml").status().message().find("episodes"),
            std::string::npos);
  // An explicit empty selection is an error, not the whole split.
  root = {{"dataset", "x"}, {"run_dir", "y"}, {"episodes", Json::array()}};
  EXPECT_NE(RunConfig::FromJson(root, "run.yaml").status().message().find("empty list"),
            std::string::npos);
  root = {{"dataset", "x"}, {"run_dir", "y"}, {"policy", {{"type", "gpt"}}}};
  EXPECT_FALSE(RunConfig::FromJson(root, "run.yaml").ok());
  auto missing = Config("oracle", "m");
  ASSERT_OK_R(missing);
  missing->episodes = {999999};
  auto r = jobs::Run(*missing, false);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("episode 999999"), std::string::npos);
}

// nav.query decides how geodesics are searched, so it is part of the
// run's identity; habitat-sim's semantics unless a config says otherwise.
TEST(RunConfigTest, NavQueryIsReadByNavAndInTheIdentity) {
  Json root = {{"dataset", "x"}, {"run_dir", "y"}};
  auto plain = RunConfig::FromJson(root, "run.yaml");
  ASSERT_OK_R(plain);
  EXPECT_EQ(plain->nav.mode, nav::QueryMode::kHabitat);
  EXPECT_EQ(plain->ToJson()["nav"], Json({{"query", "habitat"}, {"allow_sliding", true}}));
  root["nav"] = {{"query", "large"}, {"allow_sliding", false}};
  auto large = RunConfig::FromJson(root, "run.yaml");
  ASSERT_OK_R(large);
  EXPECT_EQ(large->nav.mode, nav::QueryMode::kLarge);
  EXPECT_FALSE(large->nav.allow_sliding);
  EXPECT_NE(large->ToJson().dump(), plain->ToJson().dump());
  root["nav"] = {{"query", "exact"}};
  auto bad = RunConfig::FromJson(root, "run.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("nav.query"), std::string::npos) << bad.status().message();
  EXPECT_NE(bad.status().message().find("habitat"), std::string::npos) << bad.status().message();
  root["nav"] = {{"qurey", "large"}};
  bad = RunConfig::FromJson(root, "run.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("nav.qurey"), std::string::npos) << bad.status().message();
}

// A run over a hall whose corridor is longer than habitat-sim's search
// budget: every such geodesic is "no path", counted per episode, and shown
// by agnav status and the report's notes; nav.query: large finds the paths.
TEST(NavLimitTest, QueriesPastHabitatsBudgetAreCountedInStatusAndTheReport) {
  testing::TempDir dir;
  auto ds = store::Dataset::Open(dir / "ds", /*create=*/true);
  ASSERT_OK_R(ds);
  store::ScenePack pack;
  pack.mesh = testing::PillarHall(300);
  nav::SceneNavReport nav_report;
  ASSERT_OK(nav::AddNavMesh({}, &pack, &nav_report));
  auto written = store::WritePack((*ds)->PackPath("hall"), pack);
  ASSERT_OK_R(written);
  store::SceneRecord rec;
  rec.scene_id = "hall";
  rec.pack_file = "scenes/hall.agscene";
  rec.pack_bytes = written->file_bytes;
  rec.ingested_at = "2026-12-18T00:00:00Z";
  ASSERT_OK((*ds)->UpsertScene(rec));
  store::Episode e;
  e.split = "val";
  e.episode_id = 7;
  e.scene_id = "hall";
  e.scene_path = "hall.glb";
  e.instruction_text = "Walk to the far end of the hall.";
  e.start_position = {0.3, 0.0, 0.8};
  e.goals = {{{150.7, 0.0, 0.8}, 3.0}};
  ASSERT_OK((*ds)->ReplaceSplit("val", {e}));
  auto run = [&](const std::string& name, const std::string& query) {
    Json root = {
        {"dataset", dir / "ds"},     {"split", "val"},
        {"run_dir", dir / name},     {"sim", {{"width", 32}, {"height", 32}, {"max_decisions", 2}}},
        {"nav", {{"query", query}}}, {"policy", {{"type", "random"}, {"seed", 3}}}};
    auto c = RunConfig::FromJson(root, "test.yaml");
    EXPECT_TRUE(c.ok()) << c.status().ToString();
    auto s = jobs::Run(*c, false);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    auto st = InspectRun(dir / name);
    EXPECT_TRUE(st.ok()) << st.status().ToString();
    return st.ok() ? *st : RunStatus{};
  };
  RunStatus habitat = run("habitat", "habitat");
  EXPECT_EQ(habitat.total.done, 1);
  EXPECT_EQ(habitat.total.nav_limit_episodes, 1);
  EXPECT_GE(habitat.total.nav_limit_hits, 1);  // d0 at least, and every step's distance
  auto report = report::LoadRunReport(dir / "habitat", std::nullopt);
  ASSERT_OK_R(report);
  EXPECT_EQ(report->nav_limit_hits, habitat.total.nav_limit_hits);
  const std::string table =
      report::RenderTable(report::TableKind::kMain, {*report}, {}, report::TableFormat::kMarkdown);
  EXPECT_NE(table.find(std::to_string(habitat.total.nav_limit_hits) +
                       " geodesic queries in 1 episodes ran past their search budget"),
            std::string::npos)
      << table;
  RunStatus large = run("large", "large");
  EXPECT_EQ(large.total.done, 1);
  EXPECT_EQ(large.total.nav_limit_hits, 0);
}

// Every shipped config parses, with the keys this build knows.
TEST(ShippedConfigsTest, EveryConfigLoads) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(testing::SourcePath("configs"))) {
    if (e.path().extension() != ".yaml") continue;
    auto c = LoadRunConfig(e.path().string(), {});
    EXPECT_TRUE(c.ok()) << e.path() << ": " << c.status().ToString();
    ++n;
  }
  EXPECT_GE(n, 14);
  auto main = LoadRunConfig(testing::SourcePath("configs/agenticnav.yaml"), {});
  ASSERT_OK_R(main);
  EXPECT_EQ(main->policy.openai.model, "gpt-5.5");
  EXPECT_EQ(main->harness.enabled_tools.size(), 4u);
  auto no_memory = LoadRunConfig(testing::SourcePath("configs/ablation-no-memory.yaml"), {});
  ASSERT_OK_R(no_memory);
  EXPECT_FALSE(no_memory->harness.map_image);
  EXPECT_FALSE(no_memory->harness.HasTool("recall"));
  auto waypoints =
      LoadRunConfig(testing::SourcePath("configs/ablation-waypoint-candidates.yaml"), {});
  ASSERT_OK_R(waypoints);
  EXPECT_EQ(waypoints->harness.action, agent::ActionMode::kCandidates);
  EXPECT_EQ(waypoints->harness.candidates.max_candidates, 5);
  EXPECT_EQ(main->harness.action, agent::ActionMode::kPixel);
  // The action is part of the run's identity (it changes every prompt).
  EXPECT_NE(waypoints->harness.ToJson()["harness"].value("action", ""),
            main->harness.ToJson()["harness"].value("action", ""));
}

}  // namespace
}  // namespace agnav::jobs
