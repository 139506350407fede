// `agnav run` end to end, with kill -9 at random points: after each restart
// the run finishes with metrics identical to an uninterrupted run.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>
#include <thread>

#include "base/file.h"
#include "store/sqlite.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

using Json = nlohmann::json;
using testing::RunAgnav;

std::string WriteConfig(const testing::TempDir& dir, const std::string& name) {
  std::string path = dir / (name + ".yaml");
  std::string text = "dataset: " + dir / "ds" + "\nsplit: val\nrun_dir: " + dir / name +
                     "\nsim: {width: 384, height: 384}\npolicy: {type: oracle}\n";
  EXPECT_TRUE(WriteFileAtomic(path, text).ok());
  return path;
}

int64_t CommittedSteps(const std::string& db_path) {
  if (!FileExists(db_path)) return 0;
  store::Db::Options o;
  o.create = false;
  o.read_only = true;  // no journal-mode PRAGMA racing the run's own setup
  o.busy_timeout_ms = 50;
  auto db = store::Db::Open(db_path, o);
  if (!db.ok()) return 0;
  auto q = (*db)->Prepare("SELECT COUNT(*) FROM steps");
  if (!q.ok()) return 0;
  auto row = q->Step();
  return row.ok() && *row ? q->ColumnInt(0) : 0;
}

// Episode id -> metrics, from `run --json` of a finished run.
Json EpisodeMetrics(const std::string& db_path) {
  store::Db::Options o;
  o.create = false;
  auto db = store::Db::Open(db_path, o);
  EXPECT_TRUE(db.ok());
  auto q = (*db)->Prepare("SELECT episode_id, status, metrics FROM episodes ORDER BY episode_id");
  Json out = Json::object();
  while (true) {
    auto row = q->Step();
    if (!row.ok() || !*row) break;
    out[std::to_string(q->ColumnInt(0))] = {{"status", q->ColumnText(1)},
                                            {"metrics", Json::parse(q->ColumnText(2))}};
  }
  return out;
}

// Synthesizes `scenes` apartments with `episodes` episodes into dir/ds.
void Synthesize(const testing::TempDir& dir, int scenes, int episodes, int seed) {
  auto synth = RunAgnav("synth --out '" + dir / "synth" + "' --scenes " + std::to_string(scenes) +
                        " --episodes " + std::to_string(episodes) + " --seed " +
                        std::to_string(seed) + " --dataset '" + dir / "ds" + "'");
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
}

TEST(RunCliTest, KillNineAtRandomPointsThenResumeGivesTheSameMetrics) {
  testing::TempDir dir;
  ASSERT_NO_FATAL_FAILURE(Synthesize(dir, 2, 8, 4));
  auto reference = RunAgnav("--json run '" + WriteConfig(dir, "reference") + "'");
  ASSERT_EQ(reference.exit_code, 0) << reference.err;
  // The progress line (stderr is no TTY here: plain lines) counts episodes
  // and steps, tokens and cost.
  EXPECT_NE(reference.err.find("episodes 8/8"), std::string::npos) << reference.err;
  EXPECT_NE(reference.err.find("ETA 0:00  steps "), std::string::npos) << reference.err;
  EXPECT_NE(reference.err.find("tokens, 0 cached, $0.00"), std::string::npos) << reference.err;
  const int64_t total_steps = CommittedSteps(dir / "reference/run.sqlite");
  ASSERT_GT(total_steps, 8);

  const std::string config = WriteConfig(dir, "crashed");
  const std::string db = dir / "crashed/run.sqlite";
  std::mt19937 rng(7);
  int kills = 0;
  for (int round = 0; round < 5; ++round) {
    int64_t before = CommittedSteps(db);
    int64_t target = before + 1 + rng() % 4;  // kill after a few more steps
    int pid = testing::SpawnAgnav({"run", config});
    auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    int status = 0;
    bool exited = false;
    while (std::chrono::steady_clock::now() < deadline) {
      if (::waitpid(pid, &status, WNOHANG) == pid) {
        exited = true;
        break;
      }
      if (CommittedSteps(db) >= target) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (exited) {  // finished before the kill point
      EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the run failed: " << status;
      break;
    }
    // Somewhere inside the next step: rendering, a tool call or a commit.
    std::this_thread::sleep_for(std::chrono::milliseconds(rng() % 20));
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
    ++kills;
  }
  EXPECT_GE(kills, 2) << "the run finished too fast to be interrupted";
  auto finish = RunAgnav("--json run '" + config + "'");
  ASSERT_EQ(finish.exit_code, 0) << finish.err;
  EXPECT_NE(finish.err.find("episodes 8/8"), std::string::npos) << finish.err;
  Json summary = Json::parse(finish.out);
  EXPECT_EQ(summary["done"], 8);
  EXPECT_EQ(summary["failed"], 0);
  EXPECT_EQ(EpisodeMetrics(db), EpisodeMetrics(dir / "reference/run.sqlite"));
  EXPECT_EQ(CommittedSteps(db), total_steps);  // no step counted twice
  EXPECT_EQ(summary["aggregate"], Json::parse(reference.out)["aggregate"]);
}

TEST(RunCliTest, BadConfigIsAUsageOfTheFileNotACrash) {
  testing::TempDir dir;
  ASSERT_TRUE(WriteFileAtomic(dir / "bad.yaml", "dataset: x\nrun_dir: y\nsim: {veiws: 4}\n").ok());
  auto r = RunAgnav("run '" + dir / "bad.yaml" + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("bad.yaml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("sim.veiws"), std::string::npos) << r.err;
  EXPECT_FALSE(FileExists(dir / "y/run.sqlite"));
}

// Re-scoring reads run.sqlite only: with the dataset moved away (no pack,
// no navmesh can be opened) it reproduces the run's own numbers, and a
// smaller success distance lowers SR exactly as the stored distances say.
TEST(RunCliTest, RescoreReproducesTheRunFromItsStoreAlone) {
  testing::TempDir dir;
  ASSERT_NO_FATAL_FAILURE(Synthesize(dir, 1, 6, 9));
  auto run = RunAgnav("--json run '" + WriteConfig(dir, "r") + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  Json ran = Json::parse(run.out);
  std::filesystem::rename(dir / "ds", dir / "ds-moved");
  auto same = RunAgnav("--json rescore '" + dir / "r" + "'");
  ASSERT_EQ(same.exit_code, 0) << same.err;
  Json rescored = Json::parse(same.out);
  EXPECT_EQ(rescored["aggregate"], ran["aggregate"]);
  EXPECT_EQ(rescored["options"]["protocol"], "vlnce");
  EXPECT_EQ(rescored["options"]["dtw"], "fast");
  Json stored = EpisodeMetrics(dir / "r/run.sqlite");
  ASSERT_EQ(rescored["episodes"].size(), 6u);
  for (const auto& [id, m] : rescored["episodes"].items()) {
    for (const auto& [key, value] : m.items()) {
      EXPECT_EQ(value, stored[id]["metrics"][key]) << "episode " << id << " " << key;
    }
  }
  // Success within 0.5 m: the episodes that stopped with NE < 0.5.
  auto tight = RunAgnav("--json rescore '" + dir / "r" + "' --success-distance 0.5");
  ASSERT_EQ(tight.exit_code, 0) << tight.err;
  Json t = Json::parse(tight.out);
  int expect = 0;
  for (const auto& [id, m] : stored.items()) {
    expect += m["metrics"]["called_stop"].get<bool>() &&
              m["metrics"]["distance_to_goal"].get<double>() < 0.5;
  }
  EXPECT_DOUBLE_EQ(t["aggregate"]["success"].get<double>(), expect / 6.0);
  EXPECT_LT(t["aggregate"]["success"].get<double>(), ran["aggregate"]["success"].get<double>());
  EXPECT_EQ(t["options"]["success_distance_m"], 0.5);
  // Open-Nav's protocol and exact DTW on the same trajectories.
  auto opennav = RunAgnav("--json rescore '" + dir / "r" + "' --protocol opennav --dtw exact");
  ASSERT_EQ(opennav.exit_code, 0) << opennav.err;
  EXPECT_NE(opennav.err.find("protocol opennav"), std::string::npos) << opennav.err;
  EXPECT_GE(Json::parse(opennav.out)["aggregate"]["success"].get<double>(),
            ran["aggregate"]["success"].get<double>());  // <= and no STOP: never fewer
  // Export: VLN-CE's inference format (start + every sub-step, STOP on the
  // last state of episodes that called it) and one JSON line per episode.
  auto vlnce = RunAgnav("export '" + dir / "r" + "' --format vlnce");
  ASSERT_EQ(vlnce.exit_code, 0) << vlnce.err;
  Json states = Json::parse(vlnce.out);
  ASSERT_EQ(states.size(), 6u);
  for (const auto& [id, list] : states.items()) {
    ASSERT_FALSE(list.empty());
    EXPECT_EQ(list.back()["stop"].get<bool>(), stored[id]["metrics"]["called_stop"].get<bool>());
    double walked = 0;
    for (size_t i = 1; i < list.size(); ++i) {
      const Json &a = list[i - 1]["position"], &b = list[i]["position"];
      walked += std::hypot(std::hypot(b[0].get<double>() - a[0].get<double>(),
                                      b[1].get<double>() - a[1].get<double>()),
                           b[2].get<double>() - a[2].get<double>());
      EXPECT_GE(list[i]["heading"].get<double>(), 0);
      EXPECT_LT(list[i]["heading"].get<double>(), 2 * M_PI);
    }
    EXPECT_NEAR(walked, stored[id]["metrics"]["path_length"].get<double>(), 1e-9) << id;
  }
  // One state per low-level action after the start.
  for (const auto& [id, list] : states.items()) {
    EXPECT_EQ(list.size() - 1, stored[id]["metrics"]["actions"].get<size_t>()) << id;
  }
  // Export -> import round trip: scored again on the dataset's navmeshes
  // (the geodesic distances recomputed), the same metrics; collisions are
  // not in the format (null).
  ASSERT_OK(WriteFileAtomic(dir / "traj.json", vlnce.out));
  auto imported = RunAgnav("--json import trajectories '" + dir / "traj.json" + "' --dataset '" +
                           dir / "ds-moved" + "' --episodes val --run-dir '" + dir / "imp" + "'");
  ASSERT_EQ(imported.exit_code, 0) << imported.err;
  Json imp = Json::parse(imported.out);
  ASSERT_EQ(imp["episodes"].size(), 6u);
  for (const auto& [id, m] : imp["episodes"].items()) {
    for (const auto& [key, value] : m.items()) {
      if (key == "collisions") {
        EXPECT_TRUE(value.is_null());
        continue;
      }
      EXPECT_NEAR(value.get<double>(), stored[id]["metrics"][key].get<double>(), 1e-9)
          << "episode " << id << " " << key;
    }
  }
  // The imported run is a run: rescore and report read it.
  auto again = RunAgnav("--json rescore '" + dir / "imp" + "'");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NEAR(Json::parse(again.out)["aggregate"]["spl"].get<double>(),
              ran["aggregate"]["spl"].get<double>(), 1e-9);
  EXPECT_TRUE(Json::parse(again.out)["aggregate"]["collisions"].is_null());  // still unknown
  auto table = RunAgnav("report '" + dir / "imp" + "' --table main");
  ASSERT_EQ(table.exit_code, 0) << table.err;
  EXPECT_NE(table.out.find("| Imported (traj.json) |"), std::string::npos) << table.out;
  // An id that is not in the split is an error naming it; nothing is stored.
  ASSERT_OK(WriteFileAtomic(dir / "bad.json", R"({"424242": [{"position": [0, 0, 0]}]})"));
  auto bad_id = RunAgnav("import trajectories '" + dir / "bad.json" + "' --dataset '" +
                         dir / "ds-moved" + "' --episodes val --run-dir '" + dir / "bad" + "'");
  EXPECT_NE(bad_id.exit_code, 0);
  EXPECT_NE(bad_id.err.find("episode 424242"), std::string::npos) << bad_id.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "bad"));

  auto lines = RunAgnav("export '" + dir / "r" + "' --format jsonl");
  ASSERT_EQ(lines.exit_code, 0) << lines.err;
  EXPECT_EQ(std::count(lines.out.begin(), lines.out.end(), '\n'), 6);
  Json first = Json::parse(lines.out.substr(0, lines.out.find('\n')));
  EXPECT_EQ(first["metrics"],
            stored[std::to_string(first["episode_id"].get<int64_t>())]["metrics"]);
  EXPECT_NE(RunAgnav("--json export '" + dir / "r" + "'").exit_code, 0);  // --json needs --out

  auto bad = RunAgnav("rescore '" + dir / "r" + "' --protocol habitat");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("vlnce or opennav"), std::string::npos) << bad.err;
  auto missing = RunAgnav("rescore '" + dir / "nothing" + "'");
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.err.find("no run store"), std::string::npos) << missing.err;
}

// The scheduler's commands end to end: --plan, shards, status, merge.
// `report --protocol vlnce,opennav`: a row per run per protocol, tagged and
// grouped, in every table format; the note names each group's rule. The
// oracle's SPL differs between the two (Open-Nav leaves the last move out
// of the path), so the rows are really re-scored.
TEST(RunCliTest, ReportGivesARowPerRunPerProtocolInEveryFormat) {
  testing::TempDir dir;
  ASSERT_NO_FATAL_FAILURE(Synthesize(dir, 1, 6, 9));
  std::string random = dir / "random.yaml";
  ASSERT_TRUE(WriteFileAtomic(random, "dataset: " + dir / "ds" + "\nsplit: val\nrun_dir: " +
                                          dir / "rand" +
                                          "\nsim: {width: 128, height: 128}\n"
                                          "policy: {type: random, seed: 3}\n")
                  .ok());
  ASSERT_EQ(RunAgnav("run '" + WriteConfig(dir, "r") + "'").exit_code, 0);
  ASSERT_EQ(RunAgnav("run '" + random + "'").exit_code, 0);
  const std::string runs = "'" + dir / "r" + "' '" + dir / "rand" + "'";
  auto md = RunAgnav("report " + runs + " --protocol vlnce,opennav --table main");
  ASSERT_EQ(md.exit_code, 0) << md.err;
  // The rows in order: each protocol's group, each run in it.
  const std::vector<std::string> order = {"*agnav runs [vlnce]*", "| Oracle [vlnce] |",
                                          "| Random [vlnce] |",   "*agnav runs [opennav]*",
                                          "| Oracle [opennav] |", "| Random [opennav] |"};
  size_t at = 0;
  for (const std::string& s : order) {
    const size_t found = md.out.find(s, at);
    ASSERT_NE(found, std::string::npos) << s << " (in order) in\n" << md.out;
    at = found;
  }
  EXPECT_NE(md.out.find("vlnce: success is STOP called within < 3.0 m of the goal"),
            std::string::npos);
  EXPECT_NE(md.out.find("opennav: success is ending within <= 3.0 m of the goal, STOP not "
                        "required"),
            std::string::npos);
  // The SPL columns differ: both rows are scored, not copied.
  auto json = RunAgnav("--json report " + runs + " --protocol vlnce,opennav --table main --out '" +
                       dir / "md" + "'");
  ASSERT_EQ(json.exit_code, 0) << json.err;
  const Json summary = Json::parse(json.out);
  ASSERT_EQ(summary["runs"].size(), 4u) << json.out;
  EXPECT_EQ(summary["runs"][0]["options"]["protocol"], "vlnce");
  EXPECT_EQ(summary["runs"][2]["options"]["protocol"], "opennav");
  EXPECT_NE(summary["runs"][0]["aggregate"]["spl"], summary["runs"][2]["aggregate"]["spl"]);
  for (const std::string format : {"csv", "latex"}) {
    auto out = RunAgnav("report " + runs + " --protocol vlnce,opennav --table main --format " +
                        format);
    ASSERT_EQ(out.exit_code, 0) << format << ": " << out.err;
    for (const std::string row : {"Oracle [vlnce]", "Random [vlnce]", "Oracle [opennav]",
                                  "Random [opennav]"}) {
      EXPECT_NE(out.out.find(row), std::string::npos) << format << ": " << row << "\n" << out.out;
    }
    EXPECT_NE(out.out.find("agnav runs [opennav]"), std::string::npos) << format;
  }
  auto html = RunAgnav("report " + runs + " --protocol vlnce,opennav --format html --no-images "
                       "--out '" + dir / "html" + "'");
  ASSERT_EQ(html.exit_code, 0) << html.err;
  auto index = ReadFile(dir / "html/index.html");
  ASSERT_TRUE(index.ok());
  for (const std::string row : {"Oracle [vlnce]", "Random [opennav]", "agnav runs [opennav]"}) {
    EXPECT_NE(index->find(row), std::string::npos) << "html: " << row;
  }
}

TEST(RunCliTest, ShardsStatusAndMergeThroughTheCommands) {
  testing::TempDir dir;
  Synthesize(dir, 2, 6, 4);
  const std::string config = WriteConfig(dir, "sharded");
  auto plan =
      RunAgnav("run '" + config + "' --shard 1/3 --plan --store-dir '" + dir / "local" + "'");
  ASSERT_EQ(plan.exit_code, 0) << plan.err;
  EXPECT_NE(plan.out.find("shard=1/3\n"), std::string::npos) << plan.out;
  EXPECT_NE(plan.out.find("store=" + dir / "local/shard-1-of-3.sqlite\n"), std::string::npos)
      << plan.out;
  EXPECT_FALSE(FileExists(dir / "local"));  // a plan writes nothing
  for (const char* shard : {"0/3", "2/3"}) {
    auto r = RunAgnav("run '" + config + "' --shard " + shard + " --parallel 2");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  auto status = RunAgnav("status '" + dir / "sharded" + "'");
  ASSERT_EQ(status.exit_code, 0) << status.err;
  EXPECT_NE(status.err.find("3 shards"), std::string::npos) << status.err;
  EXPECT_NE(status.err.find("1/3          not started (no file)"), std::string::npos) << status.err;
  auto report = RunAgnav("report '" + dir / "sharded" + "'");
  EXPECT_EQ(report.exit_code, 1);
  EXPECT_NE(report.err.find("not merged yet: agnav merge"), std::string::npos) << report.err;
  auto partial = RunAgnav("--json merge '" + dir / "sharded" + "'");
  EXPECT_EQ(partial.exit_code, 3) << partial.err;  // partial: shard 1 missing
  EXPECT_EQ(Json::parse(partial.out)["missing_shards"], Json::array({1}));
  auto last = RunAgnav("run '" + config + "' --shard 1/3");
  ASSERT_EQ(last.exit_code, 0) << last.err;
  auto merged = RunAgnav("--json merge '" + dir / "sharded" + "'");
  ASSERT_EQ(merged.exit_code, 0) << merged.err;
  const Json m = Json::parse(merged.out);
  EXPECT_EQ(m["done"], 6);
  EXPECT_EQ(m["episodes"], 6);
  auto after = RunAgnav("--json status '" + dir / "sharded" + "'");
  ASSERT_EQ(after.exit_code, 0) << after.err;
  const Json st = Json::parse(after.out);
  EXPECT_TRUE(st["merged"].get<bool>());
  EXPECT_FALSE(st["merge_stale"].get<bool>());
  EXPECT_EQ(st["total"]["done"], 6);
  EXPECT_EQ(st["stores"].size(), 3u);
  auto rescored = RunAgnav("--json rescore '" + dir / "sharded" + "'");
  ASSERT_EQ(rescored.exit_code, 0) << rescored.err;
  EXPECT_EQ(Json::parse(rescored.out)["aggregate"]["episodes"], 6);
}

}  // namespace
}  // namespace agnav
