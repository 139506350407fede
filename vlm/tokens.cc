#include "vlm/tokens.h"

#include <algorithm>
#include <cmath>

#include "base/base64.h"

namespace agnav::vlm {
namespace {

int Be16(std::string_view b, size_t at) {
  return (static_cast<unsigned char>(b[at]) << 8) | static_cast<unsigned char>(b[at + 1]);
}

int64_t Be32(std::string_view b, size_t at) {
  return (int64_t(Be16(b, at)) << 16) | Be16(b, at + 2);
}

}  // namespace

std::optional<ImageSize> ImageSizeOf(std::string_view b) {
  static constexpr std::string_view kPng = "\x89PNG\r\n\x1a\n";
  if (b.size() >= 24 && b.substr(0, 8) == kPng && b.substr(12, 4) == "IHDR") {
    const int64_t w = Be32(b, 16), h = Be32(b, 20);
    if (w > 0 && h > 0 && w < (1 << 20) && h < (1 << 20)) return ImageSize{int(w), int(h)};
    return std::nullopt;
  }
  if (b.size() < 4 || static_cast<unsigned char>(b[0]) != 0xFF ||
      static_cast<unsigned char>(b[1]) != 0xD8) {
    return std::nullopt;
  }
  // JPEG: walk the marker segments to the first start-of-frame.
  size_t i = 2;
  while (i + 4 <= b.size()) {
    if (static_cast<unsigned char>(b[i]) != 0xFF) return std::nullopt;
    const unsigned char m = static_cast<unsigned char>(b[i + 1]);
    if (m == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (m == 0xD8 || (m >= 0xD0 && m <= 0xD7) || m == 0x01) {  // no length
      i += 2;
      continue;
    }
    const int len = Be16(b, i + 2);
    const bool sof = m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
    if (sof) {
      if (i + 9 > b.size()) return std::nullopt;
      const int h = Be16(b, i + 5), w = Be16(b, i + 7);
      if (w > 0 && h > 0) return ImageSize{w, h};
      return std::nullopt;
    }
    if (len < 2) return std::nullopt;
    i += 2 + static_cast<size_t>(len);
  }
  return std::nullopt;
}

int64_t ImageTokens(ImageSize size, const std::string& detail) {
  if (detail == "low") return 85;
  double w = std::max(1, size.width), h = std::max(1, size.height);
  if (std::max(w, h) > 2048) {
    const double s = 2048 / std::max(w, h);
    w *= s;
    h *= s;
  }
  if (std::min(w, h) > 768) {
    const double s = 768 / std::min(w, h);
    w *= s;
    h *= s;
  }
  const int64_t tiles = int64_t(std::ceil(w / 512 - 1e-9)) * int64_t(std::ceil(h / 512 - 1e-9));
  return 85 + 170 * tiles;
}

double EstimateRequestTokens(const Json& body, size_t body_bytes, int max_tokens) {
  double image_tokens = 0;
  size_t image_bytes = 0;
  if (body.is_object() && body.contains("messages") && body["messages"].is_array()) {
    for (const Json& m : body["messages"]) {
      if (!m.is_object() || !m.contains("content") || !m["content"].is_array()) continue;
      for (const Json& part : m["content"]) {
        if (!part.is_object() || part.value("type", "") != "image_url") continue;
        const Json& image = part.value("image_url", Json());
        if (!image.is_object()) continue;
        const std::string detail = image.value("detail", "auto");
        const Json& url = image.value("url", Json());
        ImageSize size{512, 512};
        if (url.is_string()) {
          const std::string& u = url.get_ref<const std::string&>();
          image_bytes += u.size();
          const size_t comma = u.find(";base64,");
          if (u.rfind("data:", 0) == 0 && comma != std::string::npos) {
            // The header is in the first few kB.
            std::string_view b64 = std::string_view(u).substr(comma + 8);
            b64 = b64.substr(0, std::min<size_t>(b64.size(), 8192) / 4 * 4);
            if (auto bytes = Base64Decode(b64)) {
              if (auto s = ImageSizeOf(*bytes)) size = *s;
            }
          }
        }
        image_tokens += double(ImageTokens(size, detail));
      }
    }
  }
  const size_t text_bytes = body_bytes > image_bytes ? body_bytes - image_bytes : 0;
  return double(text_bytes) / 4 + image_tokens + max_tokens;
}

}  // namespace agnav::vlm
