// End-to-end: the agnav binary as a user runs it.
#include <nlohmann/json.hpp>

#include "base/file.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

using Json = nlohmann::json;
using testing::RunAgnav;
using testing::SharedData;

TEST(CliTest, IngestSceneJsonHasTheDocumentedKeys) {
  testing::TempDir dir;
  auto r =
      RunAgnav("--json ingest scene '" + SharedData("scenes/habitat_simple_room/simple_room.glb") +
               "' --id simple_room --up z --dataset '" + dir / "ds" + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Json j = Json::parse(r.out);  // stdout is exactly one JSON object
  for (const char* k : {"scene_id", "triangles", "textures", "degenerate_dropped", "bounds_min",
                        "bounds_max", "source_bytes", "pack_bytes", "seconds"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_EQ(j["triangles"], 84);
  EXPECT_NEAR(j["bounds_max"][1].get<double>(), 2.15, 0.01);
  EXPECT_EQ(j["ok"], true);
  EXPECT_NE(r.err.find("scene simple_room"), std::string::npos);  // human text on stderr
}

TEST(CliTest, IngestEpisodesJson) {
  testing::TempDir dir;
  auto r = RunAgnav("--json ingest episodes '" +
                    SharedData("r2r_ce/OpenNav_R2R-CE_100_bertidx.json.gz") + "' --gt '" +
                    SharedData("r2r_ce/val_unseen_gt.json.gz") +
                    "' --split val_unseen --dataset '" + dir / "ds" + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_EQ(j["episodes"], 100);
  EXPECT_EQ(j["gt_matched"], 100);
  EXPECT_EQ(j["scenes"]["zsNo4HB9uLZ"], 20);
  EXPECT_TRUE(j["warnings"].empty());
}

TEST(CliTest, BadInputExitsNonZeroNamingTheFile) {
  testing::TempDir dir;
  std::string bytes = *ReadFile(SharedData("r2r_ce/OpenNav_R2R-CE_100_bertidx.json.gz"));
  ASSERT_OK(WriteFileAtomic(dir / "cut.json.gz", bytes.substr(0, 1000)));
  auto r = RunAgnav("--json ingest episodes '" + dir / "cut.json.gz" + "' --split s --dataset '" +
                    dir / "ds" + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cut.json.gz: truncated gzip stream"), std::string::npos) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_EQ(j["ok"], false);
  EXPECT_NE(j["error"].get<std::string>().find("cut.json.gz"), std::string::npos);
  // Usage errors: exit 2.
  EXPECT_EQ(RunAgnav("ingest scene --id x").exit_code, 2);
  EXPECT_EQ(RunAgnav("no-such-command").exit_code, 2);
  // Regression: a bad --log-level was only a warning.
  auto level =
      RunAgnav("--log-level loud nav geodesic --dataset x --scene y --from 0,0,0 --to 1,0,0");
  EXPECT_EQ(level.exit_code, 2);
  EXPECT_NE(level.err.find("loud"), std::string::npos) << level.err;
}

TEST(CliTest, SynthIsDeterministicAndIngests) {
  testing::TempDir dir;
  auto a = RunAgnav("--json synth --out '" + dir / "a" + "' --scenes 1 --seed 5 --dataset '" +
                    dir / "ds" + "'");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  auto b = RunAgnav("synth --out '" + dir / "b" + "' --scenes 1 --seed 5");
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(*ReadFile(dir / "a/scenes/synth_000.glb"), *ReadFile(dir / "b/scenes/synth_000.glb"));
  Json j = Json::parse(a.out);
  EXPECT_GT(j["scenes"][0]["ingest"]["textures"].get<int>(), 10);
  EXPECT_TRUE(FileExists(dir / "ds/scenes/synth_000.agscene"));
}

TEST(CliTest, DemoRunsFromNothing) {
  testing::TempDir dir;
  auto r = RunAgnav("--json demo --out '" + dir / "demo" + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_EQ(j["scenes"].size(), 2u);
  EXPECT_NE(r.err.find("agnav demo: dataset"), std::string::npos);
  // Both policies ran on all 10 episodes; the oracle succeeds, random rarely.
  EXPECT_EQ(j["runs"]["oracle"]["done"], 10);
  EXPECT_EQ(j["runs"]["random"]["done"], 10);
  EXPECT_GE(j["runs"]["oracle"]["aggregate"]["success"].get<double>(), 0.8) << r.out;
  EXPECT_LE(j["runs"]["random"]["aggregate"]["success"].get<double>(), 0.3) << r.out;
  // Each policy ran as 2 local worker processes, one shard each, merged.
  for (const char* policy : {"oracle", "random"}) {
    const Json& run = j["runs"][policy];
    ASSERT_EQ(run["workers"].size(), 2u) << run.dump();
    EXPECT_EQ(run["workers"][0]["exit_code"], 0);
    EXPECT_EQ(run["workers"][0]["summary"]["shard"], "0/2");
    EXPECT_EQ(run["workers"][1]["summary"]["shard"], "1/2");
    EXPECT_EQ(run["merge"]["done"], 10);
    EXPECT_TRUE(FileExists(dir / ("demo/runs/" + std::string(policy) + "/shard-1-of-2.sqlite")));
    EXPECT_TRUE(FileExists(dir / ("demo/runs/" + std::string(policy) + "/run.sqlite")));
  }
  // A second demo resumes: nothing is run again.
  auto again = RunAgnav("--json demo --out '" + dir / "demo" + "'");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(Json::parse(again.out)["runs"]["oracle"]["skipped"], 10);
}

TEST(CliTest, BenchIngestReportsSpeedupAgainstAssimp) {
  testing::TempDir dir;
  auto r = RunAgnav("--json bench ingest --repeats 1 --work '" + dir / "w" + "' '" +
                    SharedData("scenes/habitat_stage_floor1/stage_floor1.glb") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Json j = Json::parse(r.out);
  ASSERT_EQ(j["scenes"].size(), 1u);
  const Json& s = j["scenes"][0];
  EXPECT_EQ(s["triangles"], 2048);
  EXPECT_GT(s["load_speedup"].get<double>(), 0.0);
  EXPECT_GT(s["assimp_import_s"].get<double>(), 0.0);
}

TEST(CliTest, BenchPythonRunsTheModulesBenchmarkAgainstCpp) {
  testing::TempDir dir;
  auto r =
      RunAgnav("--json bench python --size 32 --views 1 --renders 2 --work '" + dir / "w" + "'");
  if (r.err.find("without the Python module") != std::string::npos) {
    GTEST_SKIP() << "agnav built with -DAGNAV_PYTHON=OFF";
  }
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_EQ(j["benchmark"], "python");
  EXPECT_EQ(j["scene"], "synth_000");
  EXPECT_EQ(j["views"], 1);
  EXPECT_EQ(j["size"], 32);
  EXPECT_GT(j["python_rate_hz"].get<double>(), 0.0);
  EXPECT_GT(j["cpp_rate_hz"].get<double>(), 0.0);
  EXPECT_GT(j["two_threads_over_one"].get<double>(), 0.0);
  EXPECT_FALSE(j["arrays"].empty());
}

TEST(CliTest, BenchReportRescoresEveryEpisodeItWrote) {
  testing::TempDir dir;
  auto r = RunAgnav("--json bench report --episodes 30 --steps 3 --work '" + dir / "w" + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_EQ(j["episodes"], 30);
  EXPECT_EQ(j["points"], 30 * 3 * 8);
  EXPECT_EQ(j["aggregate"]["episodes"], 30);
  // Every walk stops 8 - 24 x 0.2 = 3.2 m short: no success at 3 m.
  EXPECT_NEAR(j["aggregate"]["distance_to_goal"].get<double>(), 8 - 24 * 0.2, 1e-9);
  EXPECT_EQ(j["aggregate"]["success"], 0.0);
  EXPECT_GT(j["rescore_over_read"].get<double>(), 0.0);
}

}  // namespace
}  // namespace agnav
