// One writer per run store: two `agnav run` on one run directory (a user's
// slip, a requeue racing its original) never send a request twice.
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <map>
#include <thread>

#include "base/file.h"
#include "store/run_store.h"
#include "tests/fake_openai.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

using testing::RunAgnavArgs;

// A slow model (80 ms an answer) that walks, then stops at step 2.
testing::FakeServer::Handler SlowWalker() {
  return [](const httplib::Request& q, httplib::Response& r) {
    std::this_thread::sleep_for(std::chrono::milliseconds(80));
    Json body = Json::parse(q.body);
    const std::string text = body["messages"][1]["content"][0]["text"];
    Json call = text.find("step 2 ") != std::string::npos
                    ? testing::Call("s", "stop", "{}")
                    : testing::Call("m", "move_to", R"({"view":0,"u":0.5,"v":0.85})");
    r.set_content(
        testing::Completion({{"content", nullptr}, {"tool_calls", {call}}}).dump(),
        "application/json");
  };
}

class RunLockTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto r = RunAgnavArgs({"synth", "--out", dir_ / "synth", "--scenes", "1", "--episodes", "6",
                           "--seed", "5", "--dataset", dir_ / "ds"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    server_.Script({SlowWalker()});
    config_ = dir_ / "run.yaml";
    ASSERT_TRUE(WriteFileAtomic(config_, "dataset: " + dir_ / "ds" + "\nsplit: val\nrun_dir: " +
                                             dir_ / "run" +
                                             "\nsim: {width: 64, height: 64}\npolicy: {type: "
                                             "openai, base_url: " +
                                             server_.base_url() +
                                             ", model: fake-vlm, api_key_env: ''}\n")
                    .ok());
  }
  void WaitForRequests(size_t n) {
    for (int i = 0; i < 500 && server_.requests().size() < n; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_GE(server_.requests().size(), n);
  }
  // Every request body the server got, with how often.
  std::map<std::string, int> Sent() {
    std::map<std::string, int> n;
    for (const auto& q : server_.requests()) ++n[q];
    return n;
  }
  testing::TempDir dir_;
  testing::FakeServer server_;
  std::string config_;
};

TEST_F(RunLockTest, ASecondRunRefusesAtOnceNamingTheHolderOrWaitsForIt) {
  const int first = testing::SpawnAgnav({"run", config_});
  WaitForRequests(1);
  auto refused = RunAgnavArgs({"run", config_});
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("is being written by another agnav (host="), std::string::npos)
      << refused.err;
  EXPECT_NE(refused.err.find("pid=" + std::to_string(first)), std::string::npos) << refused.err;
  EXPECT_LT(refused.seconds, 5);  // at once, not after the first ends
  const int waiter = testing::SpawnAgnav({"run", config_, "--wait"});
  int status = 0;
  ASSERT_EQ(::waitpid(first, &status, 0), first);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  ASSERT_EQ(::waitpid(waiter, &status, 0), waiter);
  EXPECT_EQ(WEXITSTATUS(status), 0);  // it waited, then found everything done
  for (const auto& [body, n] : Sent()) EXPECT_EQ(n, 1) << "a request was sent " << n << " times";
  auto store = store::RunStore::OpenReadOnly(dir_ / "run/run.sqlite");
  ASSERT_OK_R(store);
  auto episodes = (*store)->Episodes();  // held: a range-for over *temporary would dangle
  ASSERT_OK_R(episodes);
  for (const auto& e : *episodes) EXPECT_EQ(e.status, store::kEpisodeDone);
}

TEST_F(RunLockTest, TheLockOfAKilledRunIsTakenOver) {
  const int first = testing::SpawnAgnav({"run", config_});
  WaitForRequests(2);
  ::kill(first, SIGKILL);
  int status = 0;
  ::waitpid(first, &status, 0);
  auto second = RunAgnavArgs({"run", config_});
  EXPECT_EQ(second.exit_code, 0) << second.err;
  EXPECT_NE(second.err.find("taking over the lock of pid " + std::to_string(first)),
            std::string::npos)
      << second.err;
}

}  // namespace
}  // namespace agnav
