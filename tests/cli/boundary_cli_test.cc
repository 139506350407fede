// The model boundary as a user meets it, through the agnav binary against
// the loopback fake server: a proxy that echoes the Authorization header
// never gets the key into a file, a log, status or an export; a 200 MB
// answer keeps agnav's memory bounded.
#include <sys/resource.h>
#include <sys/wait.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <thread>

#include "base/file.h"
#include "tests/fake_openai.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

namespace fs = std::filesystem;
using testing::RunAgnav;

constexpr const char* kKey = "sk-proj-ECHOED-KEY-9f8e7d6c5b4a3210";

std::string Config(const testing::TempDir& dir, const testing::FakeServer& server,
                   const std::string& name, const std::string& extra = "") {
  const std::string path = dir / (name + ".yaml");
  const std::string text =
      "dataset: " + dir / "ds" + "\nsplit: val\nrun_dir: " + dir / name +
      "\nsim: {width: 64, height: 64}\npolicy: {type: openai, base_url: " + server.base_url() +
      ", model: fake-vlm, api_key_env: AGNAV_ECHO_KEY, max_retries: 1" + extra + "}\n";
  EXPECT_TRUE(WriteFileAtomic(path, text).ok());
  return path;
}

void SynthDataset(const testing::TempDir& dir, int episodes) {
  auto r = RunAgnav("synth --out '" + dir / "synth" + "' --scenes 1 --episodes " +
                    std::to_string(episodes) + " --seed 5 --dataset '" + dir / "ds" + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
}

testing::FakeServer::Handler Stop() {
  return testing::Respond(
      200, testing::Completion(
               {{"content", nullptr}, {"tool_calls", {testing::Call("s", "stop", "{}")}}}));
}

// Episode 1 meets a 400 that echoes the header (its own failure), episode 2
// a 500 twice (out of its retries: the provider's outage, waited out, and
// the probe is answered: it stops), episode 3 a 401: the run stops there
// (exit 6).
TEST(BoundaryCliTest, AnEchoedKeyIsInNoFileLogStatusExportOrReport) {
  ::setenv("AGNAV_ECHO_KEY", kKey, 1);
  testing::TempDir dir;
  SynthDataset(dir, 4);
  testing::FakeServer server;
  server.Script({testing::EchoAuthorization(400), testing::EchoAuthorization(500),
                 testing::EchoAuthorization(500), Stop(), testing::EchoAuthorization(401)});
  const std::string config = Config(dir, server, "run");
  std::vector<testing::RunResult> outputs;
  outputs.push_back(RunAgnav("--log-level debug run '" + config + "'"));
  EXPECT_EQ(outputs.back().exit_code, 6) << outputs.back().err;
  EXPECT_NE(outputs.back().err.find("HTTP 401"), std::string::npos) << outputs.back().err;
  EXPECT_NE(outputs.back().err.find("[redacted]"), std::string::npos)
      << "the server did not echo the key: this test checks nothing";
  const std::string run = "'" + dir / "run" + "'";
  outputs.push_back(RunAgnav("--json status " + run));
  EXPECT_NE(outputs.back().out.find("[redacted]"), std::string::npos)  // episode 1's error
      << outputs.back().out;
  outputs.push_back(RunAgnav("--json run '" + config + "'"));  // refused again: once
  EXPECT_EQ(outputs.back().exit_code, 6);
  EXPECT_EQ(server.requests().size(), 6u);
  for (const auto& a : server.auth()) EXPECT_EQ(a, std::string("Bearer ") + kKey);
  for (const std::string& cmd :
       {"status " + run, "--json status " + run, "export " + run + " --format jsonl",
        "export " + run + " --format vlnce", "report " + run,
        "report " + run + " --format html --out '" + dir / "html" + "'"}) {
    outputs.push_back(RunAgnav(cmd));
    EXPECT_NE(outputs.back().exit_code, 1) << cmd << ": " << outputs.back().err;
  }
  for (const auto& o : outputs) {
    EXPECT_EQ(o.out.find(kKey), std::string::npos) << o.out;
    EXPECT_EQ(o.err.find(kKey), std::string::npos) << o.err;
    EXPECT_EQ(o.err.find("ECHOED-KEY"), std::string::npos) << o.err;
  }
  int files = 0;
  for (const auto& f : fs::recursive_directory_iterator(dir.path())) {
    if (!f.is_regular_file() || f.path().string().find("/synth/") != std::string::npos) continue;
    ++files;
    auto bytes = ReadFile(f.path().string());
    ASSERT_TRUE(bytes.ok());
    EXPECT_EQ(bytes->find("ECHOED-KEY"), std::string::npos) << f.path();
  }
  EXPECT_GE(files, 4);  // run.sqlite, responses.sqlite, the configs, the report's pages
}

// A 200 MB answer: refused as it streams in past policy.max_response_mb
// (16 MB), so agnav's peak resident memory stays far below it.
TEST(BoundaryCliTest, A200MbAnswerKeepsAgnavUnder800Mb) {
  ::setenv("AGNAV_ECHO_KEY", kKey, 1);
  testing::TempDir dir;
  SynthDataset(dir, 1);
  testing::FakeServer server;
  server.Script({testing::HugeAnswer(size_t(200) << 20)});
  const std::string config = Config(dir, server, "run");
  const int pid = testing::SpawnAgnav({"run", config});
  int status = 0;
  struct rusage usage {};
  ASSERT_EQ(::wait4(pid, &status, 0, &usage), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3);  // the episode failed with the reason; the run finished
  const double peak_mb = usage.ru_maxrss / 1024.0;
  EXPECT_LT(peak_mb, 800) << "peak resident " << peak_mb << " MB";
  std::fprintf(stderr, "agnav run against a 200 MB answer: peak resident %.0f MB, %zu requests\n",
               peak_mb, server.requests().size());
  EXPECT_EQ(server.requests().size(), 2u);  // max_retries 1
  auto s = RunAgnav("--json status '" + dir / "run" + "'");
  EXPECT_NE(s.out.find("larger than 16 MB"), std::string::npos) << s.out;
}

}  // namespace
}  // namespace agnav

namespace agnav {
namespace {

// The key echoed JSON-escaped (\u0073k-...) in a 200 answer's text and in
// an error body, and a base_url that carries credentials (user:password@,
// ?key=): none of them is in any file the run writes (run store, cache,
// report, export) or on any stream, and the next request's history holds
// the echo redacted.
TEST(BoundaryCliTest, EscapedEchoesAndUrlCredentialsStayHidden) {
  ::setenv("AGNAV_ECHO_KEY", kKey, 1);
  testing::TempDir dir;
  SynthDataset(dir, 3);
  testing::FakeServer server;
  // Episode 1 is answered with the echo (two turns), episode 2 meets the
  // echo in a 400 (its own failure), episode 3 as episode 1.
  server.Script({testing::EchoAuthorizationEscaped(200), testing::EchoAuthorizationEscaped(200),
                 testing::EchoAuthorizationEscaped(400), testing::EchoAuthorizationEscaped(200)});
  const std::string password = "PASSWORD-0f9e8d7c", query_key = "QUERYKEY-1a2b3c4d5e6f";
  std::string url = server.base_url();
  url.replace(url.find("://") + 3, 0, "agnavuser:" + password + "@");
  url += "?key=" + query_key;
  const std::string config = dir / "run.yaml";
  ASSERT_TRUE(WriteFileAtomic(config, "dataset: " + dir / "ds" +
                                          "\nsplit: val\nrun_dir: " + dir / "run" +
                                          "\nsim: {width: 64, height: 64}\npolicy: {type: "
                                          "openai, base_url: '" +
                                          url +
                                          "', model: fake-vlm, api_key_env: AGNAV_ECHO_KEY, "
                                          "max_retries: 1}\n")
                  .ok());
  std::vector<testing::RunResult> outputs;
  outputs.push_back(RunAgnav("--log-level debug run '" + config + "'"));
  EXPECT_EQ(outputs.back().exit_code, 3) << outputs.back().err;  // episode 2 failed
  EXPECT_NE(outputs.back().err.find("failed: episode"), std::string::npos) << outputs.back().err;
  EXPECT_NE(outputs.back().err.find("[redacted]"), std::string::npos) << outputs.back().err;
  ASSERT_EQ(server.requests().size(), 5u);
  for (const auto& a : server.auth()) EXPECT_EQ(a, std::string("Bearer ") + kKey);
  // The echo went back to the model, redacted, in the next turn's history.
  EXPECT_NE(server.requests()[1].find("Authorization: Bearer [redacted]"), std::string::npos)
      << server.requests()[1].substr(0, 2000);
  const std::string run = "'" + dir / "run" + "'";
  for (const std::string& cmd :
       {"run '" + config + "' --plan --print-config", "--json run '" + config + "' --plan",
        "--json run '" + config + "' --plan --print-config", "status " + run,
        "--json status " + run, "export " + run + " --format jsonl", "report " + run,
        "report " + run + " --format html --out '" + dir / "html" + "'"}) {
    outputs.push_back(RunAgnav(cmd));
    EXPECT_NE(outputs.back().exit_code, 1) << cmd << ": " << outputs.back().err;
  }
  EXPECT_NE(outputs[1].out.find("://[redacted]@127.0.0.1"), std::string::npos)  // printed, hidden
      << outputs[1].out;
  EXPECT_NE(outputs[1].out.find("?key=[redacted]"), std::string::npos) << outputs[1].out;
  // However written: the key, its \u-escaped spelling, the URL's credentials.
  std::string escaped_key;
  for (unsigned char c : std::string("ECHOED-KEY")) {
    char buf[8];
    std::snprintf(buf, sizeof(buf), "\\u%04x", c);
    escaped_key += buf;
  }
  const std::vector<std::string> secrets = {"ECHOED-KEY", escaped_key, password, query_key};
  for (const auto& o : outputs) {
    for (const std::string& s : secrets) {
      EXPECT_EQ(o.out.find(s), std::string::npos) << s << " in " << o.out;
      EXPECT_EQ(o.err.find(s), std::string::npos) << s << " in " << o.err;
    }
  }
  for (const std::string& q : server.requests()) {
    for (const std::string& s : secrets) EXPECT_EQ(q.find(s), std::string::npos) << s;
  }
  int files = 0;
  for (const auto& f : fs::recursive_directory_iterator(dir.path())) {
    if (!f.is_regular_file() || f.path().string().find("/synth/") != std::string::npos ||
        f.path().extension() == ".yaml") {  // the config holds the URL as the user wrote it
      continue;
    }
    ++files;
    auto bytes = ReadFile(f.path().string());
    ASSERT_TRUE(bytes.ok());
    for (const std::string& s : secrets) {
      EXPECT_EQ(bytes->find(s), std::string::npos) << s << " in " << f.path();
    }
  }
  EXPECT_GE(files, 4);
}

}  // namespace
}  // namespace agnav

namespace agnav {
namespace {

// An outage past policy.outage_wait_s (3 s here): exit 7 with the reason,
// `agnav status` says since when the run waits, nothing is marked failed;
// with the provider back the rerun resumes and finishes (exit 0).
TEST(BoundaryCliTest, AnOutagePastTheWaitExits7AndTheRerunResumes) {
  ::setenv("AGNAV_ECHO_KEY", kKey, 1);
  testing::TempDir dir;
  SynthDataset(dir, 4);
  testing::FakeServer server;
  server.Script({testing::Respond(503, {{"error", {{"message", "Service Unavailable"}}}})});
  const std::string config =
      Config(dir, server, "run", ", outage_wait_s: 3, backoff_initial_s: 0.2, backoff_max_s: 1");
  const auto stopped = RunAgnav("run '" + config + "' --parallel 4");
  EXPECT_EQ(stopped.exit_code, 7) << stopped.err;
  EXPECT_NE(stopped.err.find("unavailable since"), std::string::npos) << stopped.err;
  EXPECT_NE(stopped.err.find("rerun to resume"), std::string::npos) << stopped.err;
  const size_t sent = server.requests().size();
  EXPECT_LE(sent, 16u);  // 4 before the outage began, then one probe at a time
  const auto status = RunAgnav("status '" + dir / "run" + "'");
  EXPECT_EQ(status.exit_code, 0) << status.err;
  // It ended waiting: no agnav runs it now, and status says so (issue 33, defect 5).
  EXPECT_NE(status.err.find("stopped while waiting for the provider (unavailable since"),
            std::string::npos)
      << status.err;
  const auto json = RunAgnav("--json status '" + dir / "run" + "'");
  const Json j = Json::parse(json.out, nullptr, false);
  ASSERT_TRUE(j.is_object()) << json.out;
  EXPECT_EQ(j["total"]["failed"], 0);
  server.Script({Stop()});
  const auto resumed = RunAgnav("run '" + config + "' --parallel 4");
  EXPECT_EQ(resumed.exit_code, 0) << resumed.err;
  const auto after = RunAgnav("--json status '" + dir / "run" + "'");
  const Json k = Json::parse(after.out, nullptr, false);
  ASSERT_TRUE(k.is_object()) << after.out;
  EXPECT_EQ(k["total"]["done"], 4);
  EXPECT_EQ(k["total"]["provider_wait"], "");
  std::fprintf(stderr, "outage past a 3 s wait: exit %d after %zu requests\n", stopped.exit_code,
               sent);
}

}  // namespace
}  // namespace agnav

namespace agnav {
namespace {

// A stop signal while agnav waits out a 120 s retry-after (a 429 rate
// limit) is obeyed within 2 s: exit 5, the episode left to resume, so a
// pod's grace period is enough to commit.
TEST(BoundaryCliTest, AStopDuringA120sRetryAfterExitsWithin2s) {
  ::setenv("AGNAV_ECHO_KEY", kKey, 1);
  testing::TempDir dir;
  SynthDataset(dir, 1);
  testing::FakeServer server;
  server.Script({testing::Respond(
      429, {{"error", {{"message", "Rate limit reached"}, {"code", "rate_limit_exceeded"}}}},
      {{"retry-after", "120"}})});
  const std::string config = Config(dir, server, "run");
  const int pid = testing::SpawnAgnav({"run", config});
  for (int i = 0; i < 300 && server.requests().empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_FALSE(server.requests().empty());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // into the 120 s wait
  const auto signalled = std::chrono::steady_clock::now();
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  const double took =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count();
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 5);
  EXPECT_LT(took, 2.0);
  std::fprintf(stderr, "stop during a 120 s retry-after: exit %d after %.2f s\n",
               WEXITSTATUS(status), took);
  EXPECT_EQ(server.requests().size(), 1u);
}

}  // namespace
}  // namespace agnav
