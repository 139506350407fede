#include "bench/replay_bench.h"

#include <atomic>
#include <filesystem>
#include <regex>

#include "base/clock.h"
#include "base/file.h"
#include "base/log.h"
#include "base/sha256.h"
#include "ingest/ingest.h"
#include "jobs/run.h"
#include "store/run_store.h"
#include "vlm/http.h"

namespace agnav::bench {
namespace {

// The scripted model: a pure function of the request, answered at once.
class ScriptedModel : public vlm::HttpTransport {
 public:
  Result<vlm::HttpResponse> Post(const vlm::HttpRequest& request) override {
    ++requests_;
    const Json body = Json::parse(request.body, nullptr, false);
    if (!body.is_object()) return Status::InvalidArgument("bench replay: request is not JSON");
    int turns = 0, step = 0;
    std::string instruction;
    for (const Json& m : body["messages"]) {
      if (m.value("role", "") == "assistant") ++turns;
      if (m.value("role", "") != "user") continue;
      const Json& content = m["content"];
      std::string text = content.is_string() ? content.get<std::string>() : "";
      if (content.is_array()) {
        for (const Json& part : content) {
          if (part.value("type", "") == "text") text += part.value("text", "");
        }
      }
      std::smatch s;
      static const std::regex kStep("Decision step ([0-9]+)");
      if (std::regex_search(text, s, kStep)) {
        step = std::stoi(s[1]);
        instruction = text.substr(0, 80);
      }
    }
    // Episodes of 4 to 12 decision steps, by their instruction.
    const int last =
        4 + static_cast<int>(
                std::stoul(Sha256Hex(std::string_view(instruction)).substr(0, 4), nullptr, 16) % 9);
    Json call;
    if (step >= last) {
      call = {
          {"id", "s"}, {"type", "function"}, {"function", {{"name", "stop"}, {"arguments", "{}"}}}};
    } else if (turns == 0) {
      call = {{"id", "q"},
              {"type", "function"},
              {"function",
               {{"name", "query_depth"},
                {"arguments",
                 R"({"points":[{"view":0,"u":0.5,"v":0.8},{"view":1,"u":0.5,"v":0.8}]})"}}}};
    } else {
      const int view = step % 4;
      call = {{"id", "m"},
              {"type", "function"},
              {"function",
               {{"name", "move_to"},
                {"arguments", "{\"view\":" + std::to_string(view) + ",\"u\":0.5,\"v\":0.8}"}}}};
    }
    Json message = {{"role", "assistant"}, {"content", "Going on."}, {"tool_calls", {call}}};
    Json reply = {
        {"id", "chatcmpl-bench"},
        {"object", "chat.completion"},
        {"choices", {{{"index", 0}, {"finish_reason", "tool_calls"}, {"message", message}}}},
        {"usage", {{"prompt_tokens", 2000}, {"completion_tokens", 40}}}};
    vlm::HttpResponse r;
    r.status = 200;
    r.body = reply.dump();
    return r;
  }
  int64_t requests() const { return requests_; }

 private:
  std::atomic<int64_t> requests_{0};
};

// Episode id -> metrics of a finished run; an error when the store cannot be
// read or an episode is not done (so an empty comparison never passes).
Result<std::map<int64_t, Json>> StoredMetrics(const std::string& path) {
  std::map<int64_t, Json> out;
  ASSIGN_OR_RETURN(auto store, store::RunStore::OpenReadOnly(path));
  ASSIGN_OR_RETURN(std::vector<store::RunEpisode> eps, store->Episodes());
  for (const auto& e : eps) {
    if (e.status != store::kEpisodeDone || e.metrics.is_null()) {
      return Status::Internal(path + ": episode " + std::to_string(e.episode_id) + " is " +
                              e.status + ", not done");
    }
    out[e.episode_id] = e.metrics;
  }
  if (out.empty()) return Status::Internal(path + ": no episodes");
  return out;
}

}  // namespace

Result<Json> BenchReplay(const BenchReplayOptions& o) {
  const std::string work = o.work + "/replay";
  const std::string dataset = work + "/ds";
  if (!FileExists(dataset + "/dataset.sqlite")) {
    ingest::SynthOptions so;
    so.out_dir = work + "/synth";
    so.scenes = o.scenes;
    so.episodes = o.episodes;
    so.seed = o.seed;
    so.split = "val";
    RETURN_IF_ERROR(ingest::SynthAndIngest(so, dataset).status());
  }
  const char* kKeyVar = "AGNAV_BENCH_REPLAY_KEY";  // the scripted model checks no key
  ::setenv(kKeyVar, "bench-replay-no-key", 0);
  auto config = [&](const std::string& name, const std::string& mode) -> Result<jobs::RunConfig> {
    Json root = {{"dataset", dataset},
                 {"split", "val"},
                 {"run_dir", work + "/runs/" + name},
                 {"sim", {{"width", o.width}, {"height", o.height}}},
                 {"policy",
                  {{"type", "openai"},
                   {"base_url", "http://bench.invalid/v1"},
                   {"model", "scripted"},
                   {"api_key_env", kKeyVar}}},
                 {"cache", {{"path", work + "/responses.sqlite"}, {"mode", mode}}}};
    return jobs::RunConfig::FromJson(root, "bench replay");
  };
  // Every measured run starts from an empty run store.
  auto fresh = [](const std::string& dir) {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  };
  auto model = std::make_shared<ScriptedModel>();
  vlm::OpenAiHooks hooks;
  hooks.transport = model;
  fresh(work + "/runs");
  for (const char* suffix : {"", "-wal", "-shm"}) {
    std::error_code ec;
    std::filesystem::remove(work + "/responses.sqlite" + suffix, ec);
  }

  ASSIGN_OR_RETURN(jobs::RunConfig record_config, config("record", "read-write"));
  Stopwatch record_time;
  ASSIGN_OR_RETURN(jobs::RunSummary recorded, jobs::Run(record_config, /*progress=*/false, hooks));
  const double record_s = record_time.Seconds();
  if (recorded.done != recorded.episodes) {
    return Status::Internal("bench replay: the recording finished " +
                            std::to_string(recorded.done) + " of " +
                            std::to_string(recorded.episodes) + " episodes");
  }
  ASSIGN_OR_RETURN(const auto expected, StoredMetrics(record_config.run_dir + "/run.sqlite"));
  log::Info("bench replay: recorded {} episodes, {} steps, {} model calls in {:.1f} s",
            recorded.done, recorded.decision_steps, model->requests(), record_s);

  Json out = {{"episodes", recorded.done},
              {"steps", recorded.decision_steps},
              {"model_calls", model->requests()},
              {"view_size", std::to_string(o.width) + "x" + std::to_string(o.height)},
              {"record",
               {{"seconds", record_s},
                {"episodes_per_s", recorded.done / record_s},
                {"steps_per_s", recorded.decision_steps / record_s}}}};
  Json replays = Json::array();
  bool identical = true;
  double base_s = 0;
  for (int k : o.parallel) {
    ASSIGN_OR_RETURN(jobs::RunConfig c, config("replay-" + std::to_string(k), "replay"));
    c.parallel = k;
    fresh(c.run_dir);
    const int64_t before = model->requests();
    Stopwatch t;
    ASSIGN_OR_RETURN(jobs::RunSummary s, jobs::Run(c, /*progress=*/false, hooks));
    const double seconds = t.Seconds();
    const int64_t http = model->requests() - before + s.requests;
    if (k == o.parallel.front()) base_s = seconds;
    ASSIGN_OR_RETURN(const auto replayed, StoredMetrics(c.run_dir + "/run.sqlite"));
    const bool same = replayed == expected;
    identical = identical && same && s.done == recorded.done;
    log::Info("bench replay: --parallel {}: {} episodes in {:.1f} s ({:.2f}/s), {} HTTP requests",
              k, s.done, seconds, s.done / seconds, http);
    replays.push_back({{"parallel", k},
                       {"seconds", seconds},
                       {"episodes_per_s", s.done / seconds},
                       {"steps_per_s", s.decision_steps / seconds},
                       {"http_requests", http},
                       {"cache_hits", s.cache_hits},
                       {"speedup_vs_first", base_s / seconds},
                       {"vs_record", record_s / seconds},
                       {"identical_results", same}});
  }
  out["replay"] = replays;
  out["identical_results"] = identical;
  return out;
}

}  // namespace agnav::bench
