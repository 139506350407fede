#include "tests/provider_fixture.h"

#include <cstdlib>

#include "base/file.h"
#include "ingest/ingest.h"

namespace agnav::testing {

Status SynthDataset(const TempDir& dir, int episodes, int scenes, uint64_t seed) {
  ingest::SynthOptions so;
  so.out_dir = dir / "synth";
  so.scenes = scenes;
  so.episodes = episodes;
  so.seed = seed;
  return ingest::SynthAndIngest(so, dir / "ds").status();
}

void Walk(const httplib::Request& q, httplib::Response& r) {
  Json body = Json::parse(q.body);
  const std::string text = body["messages"][1]["content"][0]["text"];
  const bool late = text.find("step 2 ") != std::string::npos;
  Json call =
      late ? Call("s", "stop", "{}") : Call("m", "move_to", R"({"view":0,"u":0.5,"v":0.85})");
  r.set_content(Completion({{"content", nullptr}, {"tool_calls", {call}}}).dump(),
                "application/json");
}

int AssistantTurns(const httplib::Request& q) {
  Json body = Json::parse(q.body, nullptr, false);
  int n = 0;
  for (const auto& m : body.value("messages", Json::array()))
    n += m.value("role", "") == "assistant";
  return n;
}

vlm::OpenAiOptions FakeProviderOptions(const std::string& base_url) {
  vlm::OpenAiOptions o;
  o.base_url = base_url;
  o.model = "fake-vlm";
  o.api_key_env = kFakeKeyEnv;
  return o;
}

Json FakeProviderRoot(const TempDir& dir, const std::string& run, const std::string& base_url,
                      const Json& policy) {
  Json root = {{"dataset", dir / "ds"},
               {"split", "val"},
               {"run_dir", dir / run},
               {"sim", {{"width", 64}, {"height", 64}}},
               {"policy",
                {{"type", "openai"},
                 {"base_url", base_url},
                 {"model", "fake-vlm"},
                 {"api_key_env", kFakeKeyEnv}}}};
  root["policy"].update(policy);
  return root;
}

std::string WriteConfigFile(const TempDir& dir, const std::string& name, const Json& root) {
  const std::string path = dir / (name + ".yaml");
  EXPECT_TRUE(WriteFileAtomic(path, root.dump(2) + "\n").ok()) << path;
  return path;
}

Result<jobs::RunSummary> RunTree(const Json& root, const vlm::OpenAiHooks& hooks) {
  ASSIGN_OR_RETURN(jobs::RunConfig c, jobs::RunConfig::FromJson(root, "test.yaml"));
  return jobs::Run(c, false, hooks);
}

std::vector<store::RunEpisode> StoredEpisodes(const std::string& run_dir) {
  auto store = store::RunStore::OpenReadOnly(run_dir + "/run.sqlite");
  EXPECT_TRUE(store.ok()) << store.status().ToString();
  if (!store.ok()) return {};
  auto episodes = (*store)->Episodes();
  EXPECT_TRUE(episodes.ok()) << episodes.status().ToString();
  return episodes.ok() ? *episodes : std::vector<store::RunEpisode>{};
}

void ExpectNoneFailed(const std::string& run_dir, bool none_charged) {
  for (const auto& e : StoredEpisodes(run_dir)) {
    EXPECT_NE(e.status, store::kEpisodeFailed)
        << run_dir << ": episode " << e.episode_id << ": " << e.error;
    if (none_charged) EXPECT_EQ(e.failures, 0) << run_dir << ": episode " << e.episode_id;
  }
}

Json StoredResults(const std::string& run_dir) {
  auto store = store::RunStore::OpenReadOnly(run_dir + "/run.sqlite");
  EXPECT_TRUE(store.ok()) << store.status().ToString();
  if (!store.ok()) return nullptr;
  Json out = Json::object();
  const auto episodes = (*store)->Episodes();
  EXPECT_TRUE(episodes.ok());
  if (!episodes.ok()) return nullptr;
  for (const auto& e : *episodes) {
    Json steps = Json::array();
    const auto records = (*store)->LoadSteps(e.episode_id);
    EXPECT_TRUE(records.ok());
    if (!records.ok()) return nullptr;
    for (const auto& s : *records) {
      steps.push_back({s.pose_after, s.tool_calls, s.path, s.actions});
    }
    out[std::to_string(e.episode_id)] = {
        {"status", e.status}, {"metrics", e.metrics}, {"steps", steps}};
  }
  return out;
}

Result<vlm::PolicyReply> AskOnce(vlm::Policy* policy, int64_t episode_id) {
  vlm::AskedAt at;
  at.episode_id = episode_id;
  vlm::ChatRequest req;
  req.messages = Json::array({{{"role", "user"}, {"content", "go"}}});
  return policy->Respond(req, at);
}

void ProviderTest::SetUp() { ::setenv(kFakeKeyEnv, key_.c_str(), 1); }

vlm::OpenAiHooks ProviderTest::Hooks() {
  vlm::OpenAiHooks h;
  h.sleep = [this](double s) {
    {
      std::lock_guard<std::mutex> lock(sleeps_mu_);
      sleeps_.push_back(s);
    }
    virtual_s_ += s;
  };
  h.clock = [this] { return virtual_s_.load(); };
  if (!random_jitter_) h.jitter = [] { return 0.0; };
  return h;
}

}  // namespace agnav::testing
