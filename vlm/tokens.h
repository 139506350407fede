// The tokens a request counts against a provider's tokens-per-minute
// limit, estimated before it is sent, as providers count them: text at
// about 4 bytes a token, and each image as OpenAI prices it, not as the
// bytes of its base64 data URL (a 512 x 512 JPEG view is ~40 kB of base64,
// but 255 tokens at detail high).
//
// Thread safety: pure functions.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "base/config.h"

namespace agnav::vlm {

struct ImageSize {
  int width = 0, height = 0;  // pixels
};
// The size in a PNG (IHDR) or JPEG (SOFn) header; nullopt for anything else.
std::optional<ImageSize> ImageSizeOf(std::string_view bytes);

// OpenAI's count for one image: 85 at detail "low"; otherwise (high, auto,
// unset) the image is scaled to fit 2048 x 2048, then down so its short
// side is at most 768, and each 512-px tile that covers it costs 170, plus 85.
int64_t ImageTokens(ImageSize size, const std::string& detail);

// The estimate for a Chat Completions body of `body_bytes` bytes: its text
// (the bytes outside data-URL images) at 4 bytes a token, its images by
// ImageTokens (an image whose header cannot be read counts as 512 x 512),
// and `max_tokens` (providers count the completion budget when they admit
// a request; the answer's usage settles the difference).
double EstimateRequestTokens(const Json& body, size_t body_bytes, int max_tokens);

}  // namespace agnav::vlm
