// The forecast's priors (jobs/forecast.h): a finished run's stores, read
// as untrusted input, and the paper's protocol; and the bootstrap that
// turns per-episode values into totals.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <random>
#include <set>

#include "agent/harness.h"
#include "base/file.h"
#include "jobs/forecast.h"
#include "jobs/shard.h"
#include "report/stats.h"
#include "store/run_store.h"
#include "vlm/tokens.h"

namespace agnav::jobs {
namespace {

// A store is hostile input: a field of the wrong type is read as absent,
// never thrown over.
int64_t IntAt(const Json& j, const char* key) {
  if (!j.is_object()) return 0;
  auto it = j.find(key);
  if (it == j.end() || !it->is_number()) return 0;
  const double v = it->get<double>();
  return std::isfinite(v) && v >= 0 && v < 1e12 ? static_cast<int64_t>(v) : 0;
}

double DoubleAt(const Json& j, const char* key) {
  if (!j.is_object()) return 0;
  auto it = j.find(key);
  if (it == j.end() || !it->is_number()) return 0;
  const double v = it->get<double>();
  return std::isfinite(v) && v >= 0 && v < 1e9 ? v : 0;
}

// One finished episode's model calls, summed. Calls without usage (the
// oracle's, the random policy's) are not requests.
EpisodeUse UseOf(const store::RunEpisode& e, const std::vector<store::StepRecord>& steps,
                 std::set<std::string>* keys) {
  EpisodeUse u;
  u.episode_id = e.episode_id;
  u.decisions = static_cast<int>(steps.size());
  for (const store::StepRecord& s : steps) {
    if (!s.vlm_calls.is_array()) continue;
    for (const Json& call : s.vlm_calls) {
      if (!call.is_object()) continue;
      const Json& usage = call.contains("usage") ? call["usage"] : Json();
      if (!usage.is_object() || !usage.contains("prompt_tokens")) continue;
      ++u.requests;
      u.prompt_tokens += IntAt(usage, "prompt_tokens");
      u.completion_tokens += IntAt(usage, "completion_tokens");
      if (usage.contains("prompt_tokens_details")) {
        u.cached_tokens += IntAt(usage["prompt_tokens_details"], "cached_tokens");
      }
      u.latency_s += DoubleAt(call, "latency_s");
      if (call.contains("cache_key") && call["cache_key"].is_string()) {
        keys->insert(call["cache_key"].get<std::string>());
      }
    }
  }
  u.cached_tokens = std::min(u.cached_tokens, u.prompt_tokens);
  if (e.metrics.is_object() && e.metrics.contains("success")) {
    const Json& s = e.metrics["success"];
    if (s.is_boolean()) u.success = s.get<bool>() ? 1 : 0;
    if (s.is_number()) u.success = s.get<double>() > 0.5 ? 1 : 0;
  }
  return u;
}

Status ReadStore(const std::string& path, std::vector<EpisodeUse>* out,
                 std::set<std::string>* keys) {
  ASSIGN_OR_RETURN(auto store, store::RunStore::OpenReadOnly(path));
  ASSIGN_OR_RETURN(std::vector<store::RunEpisode> episodes, store->Episodes());
  for (const store::RunEpisode& e : episodes) {
    if (e.status != store::kEpisodeDone) continue;
    ASSIGN_OR_RETURN(std::vector<store::StepRecord> steps, store->LoadSteps(e.episode_id));
    out->push_back(UseOf(e, steps, keys));
  }
  return Status::Ok();
}

// The stores that hold a run directory's episodes: run.sqlite when it is
// the only one or a merge of the shards, else the shards of the largest count.
Result<std::vector<std::string>> StoresOf(const std::string& dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    return Status::NotFound(dir + ": no such run directory");
  }
  ASSIGN_OR_RETURN(std::vector<ShardFile> shards, ListShardFiles(dir));
  const std::string merged = dir + "/run.sqlite";
  if (FileExists(merged)) {
    if (shards.empty()) return std::vector<std::string>{merged};
    ASSIGN_OR_RETURN(auto store, store::RunStore::OpenReadOnly(merged));
    ASSIGN_OR_RETURN(auto info, store->RunInfo());
    if (info.count("merged_from")) return std::vector<std::string>{merged};
  }
  if (shards.empty()) {
    return Status::NotFound(dir + ": no run.sqlite and no shard files: not a run directory");
  }
  std::vector<std::string> files;
  for (const ShardFile& f : shards) {
    if (f.shard.count == shards.back().shard.count) files.push_back(f.path);
  }
  return files;
}

// The bytes of the run directory's response caches (responses*.sqlite and
// their -wal files).
uint64_t CacheFileBytes(const std::string& dir) {
  uint64_t bytes = 0;
  std::error_code ec;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const bool cache =
        name.rfind("responses", 0) == 0 &&
        (name.size() > 7 && (name.ends_with(".sqlite") || name.ends_with(".sqlite-wal")));
    if (!cache) continue;
    std::error_code size_ec;
    const uint64_t size = std::filesystem::file_size(it->path(), size_ec);
    if (!size_ec) bytes += size;
  }
  return bytes;
}

}  // namespace

Result<std::vector<EpisodeUse>> ReadRunEpisodes(const std::string& dir,
                                                double* cache_bytes_per_request) {
  std::vector<EpisodeUse> out;
  std::set<std::string> keys;
  try {
    ASSIGN_OR_RETURN(std::vector<std::string> files, StoresOf(dir));
    for (const std::string& f : files) RETURN_IF_ERROR(ReadStore(f, &out, &keys));
  } catch (const std::exception& e) {
    return Status::DataLoss(dir + ": a run store cannot be read: " + e.what());
  }
  if (cache_bytes_per_request) {
    const uint64_t bytes = CacheFileBytes(dir);
    *cache_bytes_per_request = keys.empty() ? 0 : double(bytes) / double(keys.size());
  }
  return out;
}

Result<Prior> RunPrior(const std::string& dir) {
  Prior p;
  ASSIGN_OR_RETURN(p.episodes, ReadRunEpisodes(dir, &p.cache_bytes_per_request));
  const size_t finished = p.episodes.size();
  std::erase_if(p.episodes, [](const EpisodeUse& e) { return e.requests == 0; });
  if (p.episodes.empty()) {
    return Status::InvalidArgument(
        dir + ": none of its " + std::to_string(finished) +
        " finished episodes made a model call (an oracle or random run, or none finished): "
        "nothing to forecast from");
  }
  p.name = "run " + dir + " (" + std::to_string(p.episodes.size()) + " finished episodes; --like)";
  const std::string from = "--like " + dir;
  for (const char* k : {"decisions", "requests", "tokens", "latency"}) p.sources[k] = from;
  p.sources["cache_bytes"] = p.cache_bytes_per_request > 0
                                 ? from + ": its responses*.sqlite over the answers it names"
                                 : std::string("none in ") + dir + ": the paper prior's estimate";
  return p;
}

namespace {

// The paper prior's numbers that the paper does not give (AgenticNav
// reports SR, SPL, OSR, nDTW and NE only): assumptions, each named in
// Prior::sources.
constexpr double kPaperSuccessRate = 0.55;   // Table 1, AgenticNav-GPT-5.5
constexpr double kMoveShare = 0.7;           // of the longest move, rho_max_m - margin_m
constexpr int kStepLimitEvery = 5;           // every 5th episode runs to max_decisions
constexpr double kDefaultGeodesicM = 10;     // when the dataset has no geodesic distance
constexpr int64_t kTurnTokens = 120;         // an earlier turn: a tool call and its result
constexpr int64_t kOutputTokens = 600;       // a reasoning model's thought and one tool call
constexpr double kLatencyS = 10;             // configs/agenticnav.yaml: about 10 s a request
constexpr int64_t kCacheMinTokens = 1024;    // OpenAI caches prefixes of 1024 tokens and more,
constexpr int64_t kCacheStepTokens = 128;    // in steps of 128
constexpr double kJpegBytesPerPixel = 0.12;  // a rendered view at jpeg_quality 90
constexpr double kPngBytesPerPixel = 0.07;   // the map image and depth views

// What one request of a decision step carries: the prefix (system prompt,
// tools, instruction) and the step's own content (text, images).
struct RequestShape {
  int64_t prefix = 0, step = 0;  // tokens
  double image_bytes = 0;        // the step's images, stored once in the cache
  double text_bytes = 0;         // a request's text, in the cache's envelope
};

Result<RequestShape> ShapeOf(const RunConfig& c, const std::vector<store::Episode>& episodes) {
  const agent::HarnessConfig& h = c.harness;
  ASSIGN_OR_RETURN(std::string system, h.SystemPrompt());
  double instruction = 0;
  for (const auto& e : episodes) instruction += double(e.instruction_text.size());
  if (!episodes.empty()) instruction /= double(episodes.size());
  RequestShape r;
  r.text_bytes = double(system.size() + agent::ToolSchemas(h).dump().size()) + instruction;
  r.prefix = int64_t(r.text_bytes / 4);
  const std::string detail = h.image_detail_name() ? h.image_detail_name() : "";
  const vlm::ImageSize view{h.sim.rig.camera.width, h.sim.rig.camera.height};
  const double pixels = double(view.width) * double(view.height);
  const int views = h.sim.rig.views;
  r.step = 25 + 8 * views;  // the step text and the views' captions
  if (h.images) {
    r.step += views * vlm::ImageTokens(view, detail);
    r.image_bytes += views * pixels * kJpegBytesPerPixel;
  }
  if (h.depth_images) {
    r.step += views * vlm::ImageTokens(view, detail);
    r.image_bytes += views * pixels * kPngBytesPerPixel;
  }
  if (h.map_image) {
    r.step += vlm::ImageTokens({h.map_size_px, h.map_size_px}, detail);
    r.image_bytes += double(h.map_size_px) * h.map_size_px * kPngBytesPerPixel;
  }
  return r;
}

int64_t Cacheable(int64_t tokens) {
  return tokens < kCacheMinTokens ? 0 : tokens / kCacheStepTokens * kCacheStepTokens;
}

// One episode of `decisions` steps: 2 turns (query_depth, then move_to) on
// even steps and 3 (a second look, a recall or a Reselect) on odd ones.
// Each turn's prompt holds the step's content and the turns before it; a
// later turn's prefix is the turn before it, which the provider caches.
EpisodeUse PaperEpisode(int64_t id, int decisions, const RequestShape& r, int max_turns,
                        int max_tokens) {
  EpisodeUse u;
  u.episode_id = id;
  u.decisions = decisions;
  for (int s = 0; s < decisions; ++s) {
    const int turns = std::min(max_turns, s % 2 == 0 ? 2 : 3);
    for (int t = 0; t < turns; ++t) {
      const int64_t prompt = r.prefix + r.step + kTurnTokens * t;
      ++u.requests;
      u.prompt_tokens += prompt;
      u.cached_tokens += t == 0 ? Cacheable(r.prefix) : Cacheable(prompt - kTurnTokens);
      u.completion_tokens += std::min<int64_t>(kOutputTokens, max_tokens);
      u.latency_s += kLatencyS;
    }
  }
  return u;
}

}  // namespace

Result<Prior> PaperPrior(const RunConfig& c, const std::vector<store::Episode>& episodes) {
  ASSIGN_OR_RETURN(RequestShape r, ShapeOf(c, episodes));
  const agent::HarnessConfig& h = c.harness;
  const double metres =
      std::max(h.tools.step_m, kMoveShare * (h.tools.rho_max_m - h.tools.margin_m));
  Prior p;
  p.paper = true;
  p.name =
      "the paper's protocol (AgenticNav, section 3 and Table 1; no --like), with stated "
      "assumptions";
  for (size_t i = 0; i < episodes.size(); ++i) {
    const double geodesic = episodes[i].geodesic_distance.value_or(kDefaultGeodesicM);
    int d = int(std::ceil(std::max(0.0, geodesic) / metres)) + 1;  // the moves, then stop
    if (i % kStepLimitEvery == kStepLimitEvery - 1) d = h.sim.max_decisions;
    d = std::clamp(d, 1, h.sim.max_decisions);
    p.episodes.push_back(PaperEpisode(episodes[i].episode_id, d, r, h.max_turns_per_step,
                                      c.policy.openai.max_tokens));
    p.episodes.back().success = int(i % 20) < int(kPaperSuccessRate * 20) ? 1 : 0;
  }
  const double turns = std::min(2.5, double(h.max_turns_per_step));
  p.cache_bytes_per_request = r.image_bytes / turns + r.text_bytes + 4 * kTurnTokens + 2000;
  p.sources = {
      {"decisions",
       "assumed (the paper gives no step counts): the episode's geodesic distance over 70% of "
       "the longest move (rho_max_m - margin_m), plus the stop; every 5th episode runs to "
       "sim.max_decisions (about half of the 45% that fail, Table 1)"},
      {"requests",
       "assumed: 2 turns a step (query_depth, then move_to: section 3.1), 3 on every "
       "other step (a recall or a Reselect)"},
      {"tokens",
       "the config's system prompt, tools, views and map image (images as "
       "vlm/tokens.h counts them) and the episodes' instructions; an earlier turn adds "
       "120 tokens (assumed); output 600 a request (assumed); the cached prefix as "
       "OpenAI caches it (1024 tokens and more, in steps of 128)"},
      {"latency", "10 s a request (configs/agenticnav.yaml, jobs.parallel)"},
      {"cache_bytes",
       "assumed: JPEG views at 0.12 bytes a pixel, PNGs at 0.07, stored once a "
       "step, plus each request's text"},
      {"success_rate", "0.55 (Table 1, AgenticNav-GPT-5.5)"}};
  return p;
}

namespace {

// Uniform in [0, 1) from the generator's 53 high bits: std::mt19937_64 is
// the same everywhere, the standard's distributions are not.
double Uniform(std::mt19937_64& g) { return double(g() >> 11) * 0x1.0p-53; }

}  // namespace

Total PredictSum(const std::vector<double>& values, int64_t count) {
  Total t;
  if (values.empty() || count <= 0) return t;
  const size_t n = values.size();
  double mean = 0;
  for (double v : values) mean += v;
  mean /= double(n);
  t.mid = t.p10 = t.p90 = mean * double(count);
  if (n < 2) return t;
  constexpr int kRounds = 2000;
  constexpr int64_t kDrawAtMost = 1000;
  std::mt19937_64 g(33);
  std::vector<double> sums(kRounds), resample(n);
  for (int b = 0; b < kRounds; ++b) {
    double m = 0, m2 = 0;
    for (size_t i = 0; i < n; ++i) {
      resample[i] = values[report::UniformIndex(g, n)];
      m += resample[i];
      m2 += resample[i] * resample[i];
    }
    m /= double(n);
    double sum = 0;
    if (count <= kDrawAtMost) {
      for (int64_t k = 0; k < count; ++k) sum += resample[report::UniformIndex(g, n)];
    } else {
      // Box-Muller: the sum of `count` draws is normal to well within the
      // bootstrap's own noise.
      const double sd = std::sqrt(std::max(0.0, m2 / double(n) - m * m));
      const double z = std::sqrt(-2 * std::log(1 - Uniform(g))) * std::cos(2 * M_PI * Uniform(g));
      sum = std::max(0.0, double(count) * m + std::sqrt(double(count)) * sd * z);
    }
    sums[b] = sum;
  }
  std::sort(sums.begin(), sums.end());
  t.p10 = report::SortedQuantile(sums, 0.10);
  t.p90 = report::SortedQuantile(sums, 0.90);
  return t;
}

CostProjection ProjectCost(const std::vector<double>& per_episode_cost, int episodes_left,
                           double spent) {
  CostProjection p;
  p.total = p.p10 = p.p90 = spent;
  if (per_episode_cost.empty()) return p;
  const Total left = PredictSum(per_episode_cost, std::max(0, episodes_left));
  p.known = true;
  p.total = spent + left.mid;
  p.p10 = spent + left.p10;
  p.p90 = spent + left.p90;
  return p;
}

Json Total::ToJson() const { return Json{{"mid", mid}, {"p10", p10}, {"p90", p90}}; }

}  // namespace agnav::jobs
