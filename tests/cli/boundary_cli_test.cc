// The model boundary as a user meets it, through the agnav binary against
// the loopback fake server: a proxy that echoes the Authorization header
// never gets the key into a file, a log, status or an export; a 200 MB
// answer keeps agnav's memory bounded.
#include <sys/resource.h>
#include <sys/wait.h>

#include <filesystem>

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
  const std::string text = "dataset: " + dir / "ds" + "\nsplit: val\nrun_dir: " + dir / name +
                           "\nsim: {width: 64, height: 64}\npolicy: {type: openai, base_url: " +
                           server.base_url() +
                           ", model: fake-vlm, api_key_env: AGNAV_ECHO_KEY, max_retries: 1" +
                           extra + "}\n";
  EXPECT_TRUE(WriteFileAtomic(path, text).ok());
  return path;
}

void Synth(const testing::TempDir& dir, int episodes) {
  auto r = RunAgnav("synth --out '" + dir / "synth" + "' --scenes 1 --episodes " +
                    std::to_string(episodes) + " --seed 5 --dataset '" + dir / "ds" + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
}

testing::FakeServer::Handler Stop() {
  return testing::Respond(200, testing::Completion(
                                   {{"content", nullptr},
                                    {"tool_calls", {testing::Call("s", "stop", "{}")}}}));
}

// Episode 1 meets a 400 that echoes the header, episode 2 a 500 twice,
// episode 3 stops, episode 4 a 401: the run stops there (exit 6).
TEST(BoundaryCliTest, AnEchoedKeyIsInNoFileLogStatusExportOrReport) {
  ::setenv("AGNAV_ECHO_KEY", kKey, 1);
  testing::TempDir dir;
  Synth(dir, 4);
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
  outputs.push_back(RunAgnav("--json run '" + config + "'"));  // refused again: once
  EXPECT_EQ(outputs.back().exit_code, 6);
  EXPECT_EQ(server.requests().size(), 6u);
  for (const auto& a : server.auth()) EXPECT_EQ(a, std::string("Bearer ") + kKey);
  const std::string run = "'" + dir / "run" + "'";
  for (const std::string& cmd :
       {"status " + run, "--json status " + run, "export " + run + " --format jsonl",
        "export " + run + " --format vlnce", "report " + run,
        "report " + run + " --format html --out '" + dir / "html" + "'"}) {
    outputs.push_back(RunAgnav(cmd));
    EXPECT_NE(outputs.back().exit_code, 1) << cmd << ": " << outputs.back().err;
  }
  EXPECT_NE(outputs[3].out.find("[redacted]"), std::string::npos)  // status --json: the errors
      << outputs[3].out;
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
  Synth(dir, 1);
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
