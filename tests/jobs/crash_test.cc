// Crash safety of `agnav run` against the loopback fake model: the run is
// killed with -9 at random points (mid-call, mid-commit) many times, and
// stopped with SIGTERM; after each restart it finishes with the results of
// an uninterrupted run, and no request is sent again once its response was
// received (stored in the response cache).
#include <signal.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <random>
#include <set>
#include <thread>

#include "base/file.h"
#include "base/sha256.h"
#include "jobs/status.h"
#include "store/run_store.h"
#include "store/sqlite.h"
#include "tests/fake_openai.h"
#include "tests/provider_fixture.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

using testing::Call;
using testing::Completion;

// The fake model: a deterministic function of the request body (so a
// request sent again gets the same answer), answering a little slowly so
// that kills land mid-call. Its text names the request, so the cache shows
// which responses were received.
class Model {
 public:
  Model() {
    server_.Script({[this](const httplib::Request& q, httplib::Response& r) {
      const int slow = slow_ms_;
      ++in_flight_;
      if (slow > 0) ++slow_in_flight_;
      const std::string id = Sha256Hex(std::string_view(q.body)).substr(0, 16);
      {
        std::lock_guard<std::mutex> lock(mu_);
        bodies_.push_back(id);
      }
      Json body = Json::parse(q.body);
      int turns = 0;
      for (const auto& m : body["messages"]) turns += m["role"] == "assistant";
      Json message;
      if (turns == 0) {
        message = {{"content", "r:" + id},
                   {"tool_calls",
                    {Call("q", "query_depth", R"({"points":[{"view":0,"u":0.5,"v":0.8}]})")}}};
      } else {
        message = {{"content", "r:" + id},
                   {"tool_calls", {Call("m", "move_to", R"({"view":0,"u":0.5,"v":0.8})")}}};
      }
      // 20-50 ms: the run's time is mostly waiting, as with a real model, so
      // the kills land the same way on fast and slow machines.
      std::this_thread::sleep_for(
          std::chrono::milliseconds(slow > 0 ? slow : 20 + (id[0] % 4) * 10));
      r.set_content(Completion(message).dump(), "application/json");
      if (slow > 0) --slow_in_flight_;
      --in_flight_;
    }});
  }
  std::string base_url() const { return server_.base_url(); }
  std::vector<std::string> bodies() {
    std::lock_guard<std::mutex> lock(mu_);
    return bodies_;
  }
  int in_flight() const { return in_flight_; }
  // Calls under way that began after SetSlow(ms > 0): ones that take `ms`.
  int slow_in_flight() const { return slow_in_flight_; }
  // Every answer to a request received from now on takes `ms` (0: the usual 20-50 ms).
  void SetSlow(int ms) { slow_ms_ = ms; }

 private:
  testing::FakeServer server_;
  std::mutex mu_;
  std::vector<std::string> bodies_;
  std::atomic<int> in_flight_{0};
  std::atomic<int> slow_in_flight_{0};
  std::atomic<int> slow_ms_{0};
};

class CrashTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ::setenv("AGNAV_CRASH_KEY", "sk-crash-test", 1);
    ASSERT_OK(testing::SynthDataset(dir_, 8, /*scenes=*/2, /*seed=*/21));
  }
  // A run config file for run directory `name`.
  std::string Config(const std::string& name) {
    Json root = testing::FakeProviderRoot(dir_, name, model_.base_url(),
                                          {{"api_key_env", "AGNAV_CRASH_KEY"}, {"timeout_s", 10}});
    root["sim"]["max_decisions"] = 3;
    return testing::WriteConfigFile(dir_, name, root);
  }
  // Request ids whose responses are in the run's cache.
  std::set<std::string> Cached(const std::string& name) {
    std::set<std::string> out;
    const std::string path = dir_ / (name + "/responses.sqlite");
    if (!FileExists(path)) return out;
    store::Db::Options o;
    o.create = false;
    o.read_only = true;
    auto db = store::Db::Open(path, o);
    EXPECT_TRUE(db.ok()) << db.status().ToString();
    // A kill can land before the new file's schema was committed: nothing cached yet.
    auto schema = (*db)->Prepare("SELECT count(*) FROM sqlite_master WHERE name = 'responses'");
    EXPECT_TRUE(schema.ok());
    auto has = schema->Step();
    if (!has.ok() || !*has || schema->ColumnInt(0) == 0) return out;
    auto q = (*db)->Prepare("SELECT response FROM responses");
    EXPECT_TRUE(q.ok());
    while (true) {
      auto row = q->Step();
      if (!row.ok() || !*row) break;
      const Json m = Json::parse(q->ColumnText(0), nullptr, false);
      const std::string text = m.is_object() ? m.value("content", "") : "";
      if (text.rfind("r:", 0) == 0) out.insert(text.substr(2));
    }
    return out;
  }
  // Every episode's status, metrics and steps (what a report reads).
  Json Results(const std::string& name) { return testing::StoredResults(dir_ / name); }
  // Waits for `pid`; its exit code, or 128 + the signal that killed it.
  static int Wait(int pid) {
    int status = 0;
    ::waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  // Runs `name` to its end, 4 episodes in flight (the results are the same
  // at any --parallel); the request ids it sent.
  void RunToEnd(const std::string& config, std::vector<std::string>* sent) {
    const size_t before = model_.bodies().size();
    const int pid = testing::SpawnAgnav({"run", config, "--parallel", "4"});
    EXPECT_EQ(Wait(pid), 0);
    const auto all = model_.bodies();
    sent->insert(sent->end(), all.begin() + before, all.end());
  }

  testing::TempDir dir_;
  Model model_;
};

TEST_F(CrashTest, KilledRunsFinishWithTheUninterruptedResultsAndNeverPayTwice) {
  std::vector<std::string> reference;
  RunToEnd(Config("reference"), &reference);
  const Json expected = Results("reference");
  ASSERT_EQ(expected.size(), 8u);
  for (const auto& [id, e] : expected.items()) EXPECT_EQ(e["status"], "done") << id;
  const std::set<std::string> distinct(reference.begin(), reference.end());
  EXPECT_EQ(distinct.size(), reference.size());  // each request once

  const std::string config = Config("crashed");
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> delay_ms(100, 700);
  int kills = 0, mid_call = 0, finished_early = 0;
  std::vector<std::string> sent;
  for (int round = 0; round < 14; ++round) {
    const std::set<std::string> cached = Cached("crashed");
    const size_t before = model_.bodies().size();
    // Alternating 1 and 2 episodes in flight (not part of the run's identity).
    const int pid = testing::SpawnAgnav({"run", config, "--parallel", round % 2 ? "2" : "1"});
    if (round % 3 == 2) {
      // Every third kill waits for a model call under way: at random delays
      // alone, a loaded machine may spend them all before the first call.
      for (int i = 0; i < 1500 && model_.in_flight() == 0; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    }
    const bool in_call = model_.in_flight() > 0;
    ::kill(pid, SIGKILL);
    const int rc = Wait(pid);
    if (rc == 0) {
      ++finished_early;
      break;
    }
    EXPECT_EQ(rc, 128 + SIGKILL);
    ++kills;
    mid_call += in_call;
    const auto all = model_.bodies();
    for (size_t i = before; i < all.size(); ++i) {
      EXPECT_FALSE(cached.count(all[i])) << "request " << all[i] << " sent again in round " << round
                                         << " after its response was cached";
      sent.push_back(all[i]);
    }
  }
  const std::set<std::string> cached = Cached("crashed");
  std::vector<std::string> last;
  RunToEnd(config, &last);
  for (const auto& id : last) {
    EXPECT_FALSE(cached.count(id)) << "request " << id << " sent again after being cached";
  }
  sent.insert(sent.end(), last.begin(), last.end());
  EXPECT_EQ(Results("crashed"), expected);
  // The same requests as the uninterrupted run; a kill wastes at most the
  // requests in flight (received by the server, not yet by the run).
  EXPECT_EQ(std::set<std::string>(sent.begin(), sent.end()), distinct);
  EXPECT_LE(sent.size(), reference.size() + 2 * kills);
  EXPECT_GE(kills, 8);
  EXPECT_GE(mid_call, 1) << "no kill landed during a model call";
  std::fprintf(stderr, "%d kills (%d mid-call, %d finished early); %zu requests for %zu\n", kills,
               mid_call, finished_early, sent.size(), reference.size());
}

// SIGTERM (and SIGUSR1, Slurm's warning) finish the step, commit and exit
// with code 5; the next start finishes the run with the same results.
TEST_F(CrashTest, StopSignalsExitWithTheirCodeAndTheRunResumes) {
  std::vector<std::string> reference;
  RunToEnd(Config("reference"), &reference);
  const Json expected = Results("reference");
  for (int signo : {SIGTERM, SIGUSR1}) {
    const std::string name = signo == SIGTERM ? "term" : "usr1";
    const std::string config = Config(name);
    const int pid = testing::SpawnAgnav({"run", config, "--parallel", "2"});
    // Signalled once a few steps are committed.
    const std::string store_path = dir_ / (name + "/run.sqlite");
    for (int i = 0; i < 2000; ++i) {
      auto store = store::RunStore::OpenReadOnly(store_path);
      if (store.ok()) {
        auto usage = (*store)->StepUsage();
        if (usage.ok() && usage->steps >= 3) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ::kill(pid, signo);
    EXPECT_EQ(Wait(pid), 5) << name;
    auto store = store::RunStore::OpenReadOnly(store_path);
    ASSERT_OK_R(store);
    int done = 0;
    const auto episodes = (*store)->Episodes();
    ASSERT_OK_R(episodes);
    for (const auto& e : *episodes) done += e.status == store::kEpisodeDone;
    EXPECT_LT(done, 8) << name;
    std::vector<std::string> rest;
    RunToEnd(config, &rest);
    EXPECT_EQ(Results(name), expected) << name;
  }
}

// One stop signal waits for the model call under way; a second abandons it
// (Slurm's SIGTERM at the time limit after its USR1 warning), and the run
// still commits, exits 5 and resumes to the same results.
TEST_F(CrashTest, ASecondStopSignalAbandonsTheModelCallUnderWay) {
  std::vector<std::string> reference;
  RunToEnd(Config("reference"), &reference);
  const Json expected = Results("reference");
  const std::string config = Config("abandoned");
  const int pid = testing::SpawnAgnav({"run", config});
  for (int i = 0; i < 2000 && model_.bodies().size() < reference.size() + 4; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  model_.SetSlow(4000);
  // A slow call under way (not a usual one that began before SetSlow and
  // may end before the signal lands).
  for (int i = 0; i < 2000 && model_.slow_in_flight() == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_GT(model_.slow_in_flight(), 0);
  ::kill(pid, SIGUSR1);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  int status = 0;
  EXPECT_EQ(::waitpid(pid, &status, WNOHANG), 0) << "exited while its model call was under way";
  const auto start = std::chrono::steady_clock::now();
  ::kill(pid, SIGTERM);
  EXPECT_EQ(Wait(pid), 5);
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(waited, 2.5) << "the call was not abandoned";
  model_.SetSlow(0);
  std::vector<std::string> rest;
  RunToEnd(config, &rest);
  EXPECT_EQ(Results("abandoned"), expected);
}

// One SIGTERM is obeyed while the provider stalls (issue 33, defect 2): the
// calls under way are waited for jobs.stop_grace_s (2 s here), then
// abandoned, and the run exits 5 within the grace and 2 s more, where it
// used to wait for the answer (8 s here, timeout_s 600 against a provider
// that never answers). Nothing is marked failed; the rerun asks again and
// finishes with the undisturbed results.
TEST_F(CrashTest, OneStopSignalDuringAStallExitsWithinTheGrace) {
  std::vector<std::string> reference;
  RunToEnd(Config("reference"), &reference);
  const Json expected = Results("reference");
  const std::string config = Config("stalled");
  const int pid =
      testing::SpawnAgnav({"run", config, "--parallel", "2", "--set", "jobs.stop_grace_s=2"});
  for (int i = 0; i < 2000 && model_.bodies().size() < reference.size() + 4; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  model_.SetSlow(8000);
  for (int i = 0; i < 2000 && model_.slow_in_flight() < 2; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_EQ(model_.slow_in_flight(), 2);
  const auto start = std::chrono::steady_clock::now();
  ::kill(pid, SIGTERM);
  EXPECT_EQ(Wait(pid), 5);
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr, "one SIGTERM during a stall: exit 5 after %.2f s (stop_grace_s 2)\n",
               waited);
  EXPECT_GE(waited, 1.5) << "the calls under way were not given their grace";
  EXPECT_LT(waited, 4.0) << "the stop waited for the stalled calls";
  testing::ExpectNoneFailed(dir_ / "stalled");
  model_.SetSlow(0);
  std::vector<std::string> rest;
  RunToEnd(config, &rest);
  EXPECT_EQ(Results("stalled"), expected);
}

// No stale wait after kill -9 (issue 33, defect 5): while the run waits
// out an outage, `agnav status` says so; once the process is killed, no
// one holds the store and status says the run stopped while waiting
// (before, it said "waiting for the provider since ..." with no process
// running).
TEST_F(CrashTest, StatusSaysAKilledRunStoppedWhileWaiting) {
  testing::FakeServer down;
  down.Script({testing::Respond(503, {{"error", {{"message", "Service Unavailable"}}}})});
  Json root = testing::FakeProviderRoot(dir_, "down", down.base_url(),
                                        {{"api_key_env", "AGNAV_CRASH_KEY"}, {"max_retries", 1}});
  root["jobs"] = {{"parallel", 4}};
  const std::string config = testing::WriteConfigFile(dir_, "down", root);
  const int pid = testing::SpawnAgnav({"run", config});
  std::string waiting;
  for (int i = 0; i < 600 && waiting.empty(); ++i) {
    auto status = jobs::InspectRun(dir_ / "down");
    if (status.ok() &&
        status->total.provider_wait.rfind("waiting for the provider since", 0) == 0) {
      waiting = status->total.provider_wait;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_FALSE(waiting.empty()) << "status never said the run waits";
  ::kill(pid, SIGKILL);
  EXPECT_EQ(Wait(pid), 128 + SIGKILL);
  auto status = jobs::InspectRun(dir_ / "down");
  ASSERT_OK_R(status);
  const std::string& said = status->total.provider_wait;
  EXPECT_EQ(said.rfind("stopped while waiting for the provider", 0), 0u) << said;
  EXPECT_NE(said.find("rerun to resume"), std::string::npos) << said;
  testing::ExpectNoneFailed(dir_ / "down");
}

}  // namespace
}  // namespace agnav
