// The jobs tests' fixture: two synthetic apartments with 20 episodes,
// ingested once per test binary, and run configs over them.
#pragma once

#include "ingest/ingest.h"
#include "jobs/run.h"
#include "tests/test_util.h"

namespace agnav::jobs {

// Two synthetic apartments with 20 episodes, ingested once for all tests.
class RunTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    ingest::SynthOptions o;
    o.out_dir = *dir_ / "synth";
    o.scenes = 2;
    o.episodes = 20;
    o.seed = 11;
    auto r = ingest::SynthAndIngest(o, *dir_ / "ds");
    ASSERT_TRUE(r.ok()) << r.status().ToString();
  }
  static void TearDownTestSuite() { delete dir_; }

  static Result<RunConfig> Config(const std::string& policy, const std::string& run) {
    Json root = {{"dataset", *dir_ / "ds"},
                 {"split", "val"},
                 {"run_dir", *dir_ / run},
                 {"sim", {{"width", 160}, {"height", 160}}},
                 {"policy", policy == "random" ? Json{{"type", policy}, {"seed", 3}}
                                               : Json{{"type", policy}}}};
    return RunConfig::FromJson(root, "test.yaml");
  }
  static inline testing::TempDir* dir_ = nullptr;
};

}  // namespace agnav::jobs
