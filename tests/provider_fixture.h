// The provider-facing tests' fixture (the openai client, outages, the model
// boundary, damaged stores and crashes under a run): a synthetic dataset,
// run configs against the loopback fake provider (tests/fake_openai.h), the
// scripted model they share, runs on a virtual clock, and what a run leaves
// in its store. The heavy includes stay in provider_fixture.cc.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "jobs/run.h"
#include "store/run_store.h"
#include "tests/fake_openai.h"
#include "tests/test_util.h"
#include "vlm/openai_policy.h"
#include "vlm/policy.h"

namespace agnav::testing {

// The variable that holds the fake provider's key (ProviderTest sets it).
inline constexpr const char* kFakeKeyEnv = "AGNAV_TEST_KEY";

// `scenes` synthetic apartments with `episodes` episodes in all (seed
// `seed`), generated in dir/synth and ingested into dir/ds.
Status SynthDataset(const TempDir& dir, int episodes, int scenes = 1, uint64_t seed = 5);

// A model that walks: move_to straight ahead on the floor, stop at step 2.
void Walk(const httplib::Request& request, httplib::Response& response);

// The number of assistant turns in a request (how far the conversation is).
int AssistantTurns(const httplib::Request& request);

// The openai policy against `base_url`: model fake-vlm, its key from
// kFakeKeyEnv; everything else the defaults.
vlm::OpenAiOptions FakeProviderOptions(const std::string& base_url);

// A run config over dir/ds (split val) into dir/<run>, with 64 x 64 views and
// the openai policy against `base_url` (model fake-vlm, its key from
// kFakeKeyEnv), `policy`'s keys over that policy section.
Json FakeProviderRoot(const TempDir& dir, const std::string& run, const std::string& base_url,
                      const Json& policy = Json::object());

// Writes `root` as the config file dir/<name>.yaml (JSON is YAML) and
// returns its path.
std::string WriteConfigFile(const TempDir& dir, const std::string& name, const Json& root);

// Runs the config tree `root` (origin "test.yaml").
Result<jobs::RunSummary> RunTree(const Json& root, const vlm::OpenAiHooks& hooks = {});

// The episodes in the run store run_dir/run.sqlite.
std::vector<store::RunEpisode> StoredEpisodes(const std::string& run_dir);

// Not one episode of the run store run_dir/run.sqlite is failed, and (when
// `none_charged`) not one was charged an attempt.
void ExpectNoneFailed(const std::string& run_dir, bool none_charged = false);

// Every episode's status, metrics and steps (what a report reads), by
// episode id; null when the store cannot be read.
Json StoredResults(const std::string& run_dir);

// `policy`'s answer to one user message ("go"), asked as step 0, turn 0 of
// episode `episode_id`.
Result<vlm::PolicyReply> AskOnce(vlm::Policy* policy, int64_t episode_id = 0);

// A fake provider (server_), its key in kFakeKeyEnv, and hooks on a virtual
// clock.
class ProviderTest : public ::testing::Test {
 protected:
  explicit ProviderTest(std::string key) : key_(std::move(key)) {}
  void SetUp() override;

  // Hooks on the virtual clock: a sleep advances virtual_s_ (and is kept in
  // sleeps_) instead of sleeping. The backoff's jitter is 0, or the
  // policy's own random draw when random_jitter_ is set.
  vlm::OpenAiHooks Hooks();
  // Runs `root` with Hooks().
  Result<jobs::RunSummary> RunRoot(const Json& root) { return RunTree(root, Hooks()); }
  // FakeProviderRoot against server_.
  Json Root(const TempDir& dir, const std::string& run, const Json& policy = Json::object()) {
    return FakeProviderRoot(dir, run, server_.base_url(), policy);
  }

  const std::string key_;
  bool random_jitter_ = false;
  FakeServer server_;
  std::atomic<double> virtual_s_{0};
  std::mutex sleeps_mu_;        // the run's episode threads sleep at once
  std::vector<double> sleeps_;  // every sleep, in order
};

}  // namespace agnav::testing
