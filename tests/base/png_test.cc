#include "base/png.h"

#include <zlib.h>

#include <cstring>

#include "tests/test_util.h"

namespace agnav {
namespace {

// Extracts and inflates the (single) IDAT chunk.
std::vector<uint8_t> Inflate(const std::vector<uint8_t>& png) {
  size_t pos = 8;
  while (pos + 8 <= png.size()) {
    uint32_t len = (png[pos] << 24) | (png[pos + 1] << 16) | (png[pos + 2] << 8) | png[pos + 3];
    if (std::memcmp(&png[pos + 4], "IDAT", 4) == 0) {
      std::vector<uint8_t> out(1 << 20);
      uLongf n = out.size();
      EXPECT_EQ(uncompress(out.data(), &n, &png[pos + 8], len), Z_OK);
      out.resize(n);
      return out;
    }
    pos += 12 + len;
  }
  return {};
}

TEST(PngTest, Rgb8RoundTrip) {
  std::vector<uint8_t> px(4 * 3 * 3);
  for (size_t i = 0; i < px.size(); ++i) px[i] = static_cast<uint8_t>(i * 7);
  auto png = EncodePng({4, 3, 3, 8}, px);
  ASSERT_OK_R(png);
  auto h = PeekPng(*png);
  ASSERT_OK_R(h);
  EXPECT_EQ(h->width, 4);
  EXPECT_EQ(h->height, 3);
  EXPECT_EQ(h->channels, 3);
  std::vector<uint8_t> raw = Inflate(*png);
  ASSERT_EQ(raw.size(), 3u * (1 + 12));
  for (int y = 0; y < 3; ++y) {
    EXPECT_EQ(raw[y * 13], 0);  // filter None
    EXPECT_EQ(0, std::memcmp(&raw[y * 13 + 1], &px[y * 12], 12));
  }
}

TEST(PngTest, Gray16IsBigEndianInTheFile) {
  std::vector<uint16_t> depth_mm = {0, 1, 1000, 65535};
  auto png = EncodePng({2, 2, 1, 16}, std::span<const uint8_t>(
                                          reinterpret_cast<const uint8_t*>(depth_mm.data()), 8));
  ASSERT_OK_R(png);
  EXPECT_EQ(PeekPng(*png)->bit_depth, 16);
  std::vector<uint8_t> raw = Inflate(*png);
  ASSERT_EQ(raw.size(), 2u * 5);
  EXPECT_EQ(raw[6], 1000 >> 8);
  EXPECT_EQ(raw[7], 1000 & 0xff);
  EXPECT_FALSE(EncodePng({2, 2, 1, 16}, std::span<const uint8_t>(raw.data(), 3)).ok());
}

}  // namespace
}  // namespace agnav
