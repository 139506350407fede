// The response cache as a decorator over the openai policy (DESIGN.md
// section 5). Key = SHA-256 of a canonical envelope: key version, API family,
// the full request body as it would be sent (model, messages, tools,
// tool_choice, sampling parameters) with every data-URL image replaced by
// {"sha256", "mime"} of its bytes, and the sample index. Not the endpoint:
// the same model behind another URL (a gateway, the same vLLM server moved
// to another node) answers the same request, and the base URL is transport
// that a resumed run may change (version 1 keys had the host in them). The value is the
// assistant message verbatim, with usage, latency and attempts.
//
// Modes: read-write (hits answer, misses ask the inner policy and are
// stored), replay (hits only; a miss is NotFound naming episode, step and
// turn; no inner policy is needed), refresh (always ask, overwrite), off.
//
// Thread safety: one per episode, like the policy it wraps; the cache is shared.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "store/response_cache.h"
#include "vlm/openai_policy.h"
#include "vlm/policy.h"

namespace agnav::vlm {

enum class CacheMode { kReadWrite, kReplay, kRefresh, kOff };
inline constexpr EnumName<CacheMode> kCacheModes[] = {{CacheMode::kReadWrite, "read-write"},
                                                      {CacheMode::kReplay, "replay"},
                                                      {CacheMode::kRefresh, "refresh"},
                                                      {CacheMode::kOff, "off"}};

inline constexpr int kCacheKeyVersion = 2;

// The canonical envelope of `request` and its key; data-URL images are
// replaced by their hashes, their bytes kept in `images` for storing with
// the entry (ResponseCache::Put).
struct CacheEnvelope {
  std::string json;  // canonical (sorted keys, compact)
  std::string key;   // SHA-256 hex of json
  std::vector<store::CachedImage> images;
};
Result<CacheEnvelope> MakeCacheEnvelope(const OpenAiOptions& options, const ChatRequest& request,
                                        int sample_index);

// The request body of a stored envelope as it was sent: image hashes turned
// back into data URLs from `cache`'s images.
Result<Json> RequestAsSent(const std::string& envelope_json, store::ResponseCache* cache);

// `inner` may be null in replay mode.
std::unique_ptr<Policy> NewCachedPolicy(std::unique_ptr<Policy> inner, OpenAiOptions options,
                                        std::shared_ptr<store::ResponseCache> cache, CacheMode mode,
                                        int sample_index = 0);

}  // namespace agnav::vlm
