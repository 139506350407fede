// Text from outside made valid UTF-8 (base/utf8.h).
#include "base/utf8.h"

#include <gtest/gtest.h>

#include "base/json.h"

namespace agnav {
namespace {

TEST(Utf8Test, ValidTextIsKeptAndIllFormedBytesBecomeReplacementCharacters) {
  const std::string colon = "\xEF\xBC\x9A";  // U+FF1A FULLWIDTH COLON
  EXPECT_TRUE(IsValidUtf8("{\"view\"" + colon + "0}"));
  EXPECT_EQ(ValidUtf8("a" + colon + "b"), "a" + colon + "b");
  const std::string fffd = "\xEF\xBF\xBD";
  EXPECT_EQ(ValidUtf8("a\xFF"
                      "b"),
            "a" + fffd + "b");
  EXPECT_EQ(ValidUtf8("a\xEF\xBC"), "a" + fffd);             // a character cut short: one U+FFFD
  EXPECT_EQ(ValidUtf8("\xC0\xAF"), fffd + fffd);             // an overlong '/'
  EXPECT_EQ(ValidUtf8("\xED\xA0\x80"), fffd + fffd + fffd);  // a surrogate
  EXPECT_EQ(ValidUtf8("\xF4\x90\x80\x80"), fffd + fffd + fffd + fffd);  // above U+10FFFF
  EXPECT_TRUE(IsValidUtf8(ValidUtf8("\x80\xBF\xF0\x9F\x98")));
}

TEST(Utf8Test, APrefixNeverSplitsACharacter) {
  std::string name;
  for (int i = 0; i < 50; ++i) name += "\xE7\xA7\xBB";  // 150 bytes of U+79FB
  const std::string cut = Utf8Prefix(name, 128);
  EXPECT_EQ(cut.size(), 126u);
  EXPECT_TRUE(IsValidUtf8(cut));
  EXPECT_EQ(Utf8Prefix("abc", 2), "ab");
  EXPECT_NO_THROW((void)Json(cut).dump());
}

TEST(Utf8Test, AParseErrorQuotesWholeCharacters) {
  // nlohmann's message quotes the bytes it read, up to the bad one.
  for (const std::string text : {"{\"view\"\xEF\xBC\x9A"
                                 "0}",
                                 "{\"view\":0}\xE3\x80\x82"}) {
    auto parsed = ParseJsonBounded(text, "arguments");
    ASSERT_FALSE(parsed.ok());
    EXPECT_TRUE(IsValidUtf8(parsed.status().message())) << parsed.status().message();
    EXPECT_NO_THROW((void)Json(parsed.status().message()).dump());
  }
  EXPECT_EQ(DumpJson(Json("a\xFF")), "\"a\xEF\xBF\xBD\"");
}

// ASCII letters only: the bytes of other characters are kept, so an
// extension or a header name with UTF-8 in it stays valid.
TEST(Utf8Test, AsciiLowerChangesOnlyAsciiLetters) {
  EXPECT_EQ(AsciiLower("Scene.GLB"), "scene.glb");
  EXPECT_EQ(AsciiLower("X-Goog-Api-Key: @[`{"), "x-goog-api-key: @[`{");
  const std::string text = "\xC3\x84RGER \xC3\xA9T\xC3\x89";  // ÄRGER éTÉ
  EXPECT_EQ(AsciiLower(text), "\xC3\x84rger \xC3\xA9t\xC3\x89");
  EXPECT_TRUE(IsValidUtf8(AsciiLower(text)));
}

}  // namespace
}  // namespace agnav
