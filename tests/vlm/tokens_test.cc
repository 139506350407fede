// Request tokens as providers count them (vlm/tokens.h).
#include "vlm/tokens.h"

#include <gtest/gtest.h>

#include "base/base64.h"

namespace agnav::vlm {
namespace {

TEST(TokensTest, ImagesCostWhatOpenAiCountsNotTheirBase64Bytes) {
  // OpenAI's published examples.
  EXPECT_EQ(ImageTokens({1024, 1024}, "high"), 765);
  EXPECT_EQ(ImageTokens({2048, 4096}, "high"), 1105);
  EXPECT_EQ(ImageTokens({4096, 8192}, "low"), 85);
  EXPECT_EQ(ImageTokens({512, 512}, "auto"), 255);  // one tile, not scaled up
  EXPECT_EQ(ImageTokens({513, 500}, "high"), 425);
}

TEST(TokensTest, ImageSizesAreReadFromPngAndJpegHeaders) {
  std::string png = "\x89PNG\r\n\x1a\n";
  png += std::string("\0\0\0\x0dIHDR", 8);
  png += std::string("\0\0\x02\x00\0\0\x01\x80", 8);  // 512 x 384
  auto p = ImageSizeOf(png);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->width, 512);
  EXPECT_EQ(p->height, 384);
  // SOI, an APP0 segment of 16 bytes, then SOF0 (height 480, width 640).
  std::string jpeg = "\xFF\xD8\xFF\xE0";
  jpeg += std::string("\x00\x10", 2) + std::string(14, 'j');
  jpeg += std::string("\xFF\xC0\x00\x11\x08\x01\xE0\x02\x80", 9);
  auto j = ImageSizeOf(jpeg);
  ASSERT_TRUE(j.has_value());
  EXPECT_EQ(j->width, 640);
  EXPECT_EQ(j->height, 480);
  EXPECT_FALSE(ImageSizeOf("GIF89a").has_value());
  EXPECT_FALSE(ImageSizeOf(std::string("\xFF\xD8\xFF\xE0\x00", 5)).has_value());
}

TEST(TokensTest, ARequestWithImagesIsEstimatedByItsTextAndItsImages) {
  std::string png = "\x89PNG\r\n\x1a\n";
  png += std::string("\0\0\0\x0dIHDR", 8) + std::string("\0\0\x02\x00\0\0\x02\x00", 8);
  png += std::string(40000, 'p');  // the pixels: ~53 kB of base64
  const std::string url = "data:image/png;base64," + Base64Encode(png);
  Json body = {{"model", "m"},
               {"messages",
                {{{"role", "user"},
                  {"content",
                   {{{"type", "text"}, {"text", std::string(400, 't')}},
                    {{"type", "image_url"}, {"image_url", {{"url", url}, {"detail", "high"}}}},
                    {{"type", "image_url"}, {"image_url", {{"url", url}, {"detail", "low"}}}}}}}}}};
  const std::string text = body.dump();
  const double estimate = EstimateRequestTokens(body, text.size(), 1000);
  // 255 + 85 for the images, the rest of the body's bytes / 4, the budget.
  const double rest = double(text.size() - 2 * url.size()) / 4;
  EXPECT_DOUBLE_EQ(estimate, 255 + 85 + rest + 1000);
  EXPECT_LT(estimate, 2000);  // bytes / 4 would say ~27,000
}

}  // namespace
}  // namespace agnav::vlm
