#include "vlm/cached_policy.h"

#include <cmath>

#include "base/base64.h"
#include "base/json.h"
#include "base/log.h"
#include "base/sha256.h"
#include "vlm/answer.h"

namespace agnav::vlm {

namespace {

// Replaces data-URL images in user content parts by their hashes, keeping
// their bytes in `images`.
Status HashImages(Json* messages, std::vector<store::CachedImage>* images) {
  for (Json& m : *messages) {
    if (!m.contains("content") || !m["content"].is_array()) continue;
    for (Json& part : m["content"]) {
      if (part.value("type", "") != "image_url" || !part.contains("image_url")) continue;
      Json& image = part["image_url"];
      const std::string url = image.value("url", "");
      const std::string prefix = "data:";
      size_t comma = url.find(";base64,");
      if (url.rfind(prefix, 0) != 0 || comma == std::string::npos) continue;
      std::string mime = url.substr(prefix.size(), comma - prefix.size());
      auto bytes = Base64Decode(std::string_view(url).substr(comma + 8));
      if (!bytes) return Status::InvalidArgument("an image data URL is not valid base64");
      std::string sha = Sha256Hex(std::string_view(*bytes));
      images->push_back({sha, mime, std::move(*bytes)});
      image.erase("url");
      image["sha256"] = sha;
      image["mime"] = mime;
    }
  }
  return Status::Ok();
}

class CachedPolicy : public Policy {
 public:
  CachedPolicy(std::unique_ptr<Policy> inner, OpenAiOptions o,
               std::shared_ptr<store::ResponseCache> cache, CacheMode mode, int sample)
      : inner_(std::move(inner)),
        o_(std::move(o)),
        cache_(std::move(cache)),
        mode_(mode),
        sample_(sample) {}
  std::string name() const override { return inner_ ? inner_->name() : "replay"; }

  Result<PolicyReply> Respond(const ChatRequest& request, const AskedAt& at) override {
    if (mode_ == CacheMode::kOff) return inner_->Respond(request, at);
    ASSIGN_OR_RETURN(CacheEnvelope env, MakeCacheEnvelope(o_, request, sample_));
    if (mode_ != CacheMode::kRefresh) {
      auto hit = cache_->Get(env.key);
      // A damaged file stops the run (nothing more is written to it); an
      // entry that cannot be read now (a damaged column, a busy shared
      // cache) is asked again, as a malformed one is.
      if (!hit.ok() && hit.status().code() == Status::Code::kDataLoss) return hit.status();
      if (!hit.ok() || *hit) {
        // A cached answer is input from disk like any other: the same checks
        // as a fresh one, and a bad one is asked again (replay cannot).
        Status shape = hit.status();
        Result<Json> message = Json();
        if (shape.ok()) {
          message = ParseJsonBounded((*hit)->response, "the cached answer");
          shape = message.ok() ? CheckAssistantMessage(*message) : message.status();
          if (shape.ok()) return Hit(std::move(*message), **hit, env.key);
        }
        const std::string what =
            cache_->path() + ": entry " + env.key + " (" + at.Describe() + "): the cached answer " +
            (hit.ok() ? "is malformed: " : "cannot be read: ") + shape.message();
        if (mode_ == CacheMode::kReplay) {
          return Status::InvalidArgument(what + "; replay cannot ask the model again");
        }
        log::Warn("{}; asking the model again", what);
      } else if (mode_ == CacheMode::kReplay) {
        return Status::NotFound("replay: no cached response for " + at.Describe() + " (key " +
                                env.key + ") in " + cache_->path());
      }
    }
    ASSIGN_OR_RETURN(PolicyReply reply, inner_->Respond(request, at));
    store::CachedResponse e;
    e.key = env.key;
    e.envelope = env.json;
    e.response = DumpJson(reply.message);
    e.usage = reply.usage;
    e.latency_s = reply.latency_s;
    e.attempts = reply.attempts;
    e.images = std::move(env.images);
    RETURN_IF_ERROR(cache_->Put(e));
    reply.cache_key = env.key;
    return reply;
  }

 private:
  static Result<PolicyReply> Hit(Json message, const store::CachedResponse& hit,
                                 const std::string& key) {
    PolicyReply r;
    r.message = std::move(message);
    RedactStrings(&r.message);  // a cache written before a key was known to be one
    // Counts as a fresh answer's are, plus what the call cost and how it ended.
    r.usage = NormalizeUsage(hit.usage);
    if (hit.usage.is_object()) {
      const Json& cost = hit.usage.value("cost_usd", Json());
      if (cost.is_number() && std::isfinite(cost.get<double>()) && cost.get<double>() >= 0) {
        r.usage["cost_usd"] = cost;
      }
      const Json& finish = hit.usage.value("finish_reason", Json());
      if (finish.is_string()) r.usage["finish_reason"] = finish;
      if (hit.usage.value("mode", Json()) == "batch") r.usage["mode"] = "batch";  // as billed
    }
    r.latency_s = std::isfinite(hit.latency_s) ? hit.latency_s : 0;
    r.attempts = hit.attempts;
    r.cached = true;
    r.cache_key = key;
    return r;
  }

  std::unique_ptr<Policy> inner_;
  OpenAiOptions o_;
  std::shared_ptr<store::ResponseCache> cache_;
  CacheMode mode_;
  int sample_;
};

}  // namespace

Result<CacheEnvelope> MakeCacheEnvelope(const OpenAiOptions& o, const ChatRequest& request,
                                        int sample_index) {
  CacheEnvelope out;
  Json body = ChatCompletionBody(o, request);
  RETURN_IF_ERROR(HashImages(&body["messages"], &out.images));
  Json envelope = {{"key_version", kCacheKeyVersion},
                   {"api", "chat.completions"},
                   {"body", body},
                   {"sample_index", sample_index}};
  out.json = envelope.dump();  // nlohmann's objects are sorted: canonical
  out.key = Sha256Hex(std::string_view(out.json));
  return out;
}

Result<Json> RequestAsSent(const std::string& envelope_json, store::ResponseCache* cache) {
  Json env = Json::parse(envelope_json, nullptr, false);
  if (!env.is_object() || !env.contains("body")) {
    return Status::Corruption(cache->path() + ": an envelope is not JSON");
  }
  Json body = env["body"];
  for (Json& m : body["messages"]) {
    if (!m.contains("content") || !m["content"].is_array()) continue;
    for (Json& part : m["content"]) {
      if (part.value("type", "") != "image_url" || !part["image_url"].contains("sha256")) continue;
      Json& image = part["image_url"];
      const std::string sha = image["sha256"];
      ASSIGN_OR_RETURN(auto bytes, cache->GetImage(sha));
      if (!bytes) return Status::NotFound(cache->path() + ": image " + sha + " is missing");
      image["url"] =
          "data:" + image.value("mime", "image/jpeg") + ";base64," + Base64Encode(*bytes);
      image.erase("sha256");
      image.erase("mime");
    }
  }
  return body;
}

std::unique_ptr<Policy> NewCachedPolicy(std::unique_ptr<Policy> inner, OpenAiOptions options,
                                        std::shared_ptr<store::ResponseCache> cache, CacheMode mode,
                                        int sample_index) {
  return std::make_unique<CachedPolicy>(std::move(inner), std::move(options), std::move(cache),
                                        mode, sample_index);
}

}  // namespace agnav::vlm
