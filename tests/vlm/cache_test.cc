#include "vlm/cached_policy.h"

#include "base/base64.h"
#include "tests/test_util.h"

namespace agnav::vlm {
namespace {

ChatRequest WithImage(const std::string& bytes) {
  ChatRequest r;
  r.messages = Json::array(
      {{{"role", "user"},
        {"content",
         {{{"type", "text"}, {"text", "View 0:"}},
          {{"type", "image_url"},
           {"image_url", {{"url", "data:image/jpeg;base64," + Base64Encode(bytes)}}}}}}}});
  return r;
}

TEST(Base64Test, RoundTripsAndRejectsGarbage) {
  for (std::string s : {"", "f", "fo", "foo", "foob", "fooba", "foobar"}) {
    EXPECT_EQ(*Base64Decode(Base64Encode(s)), s);
  }
  EXPECT_EQ(Base64Encode("foobar"), "Zm9vYmFy");
  EXPECT_EQ(Base64Encode("fo"), "Zm8=");
  EXPECT_FALSE(Base64Decode("Zm9").has_value());
  EXPECT_FALSE(Base64Decode("Zm!v").has_value());
  EXPECT_FALSE(Base64Decode("Z=9v").has_value());
}

TEST(CacheTest, KeysHashImageBytesAndEverythingThatChangesTheAnswer) {
  testing::TempDir dir;
  auto cache = store::ResponseCache::Open(dir / "c.sqlite", true);
  ASSERT_OK_R(cache);
  OpenAiOptions o;
  o.model = "m";
  auto a = MakeCacheEnvelope(o, WithImage("pixels-1"), 0);
  auto same = MakeCacheEnvelope(o, WithImage("pixels-1"), 0);
  auto other_image = MakeCacheEnvelope(o, WithImage("pixels-2"), 0);
  auto other_sample = MakeCacheEnvelope(o, WithImage("pixels-1"), 1);
  OpenAiOptions warm = o;
  warm.temperature = 0.7;
  auto other_temperature = MakeCacheEnvelope(warm, WithImage("pixels-1"), 0);
  OpenAiOptions keyed = o;
  keyed.api_key_env = "SOME_OTHER_KEY";  // the key is never part of the key
  auto other_key_env = MakeCacheEnvelope(keyed, WithImage("pixels-1"), 0);
  ASSERT_OK_R(a);
  EXPECT_EQ(a->key, same->key);
  EXPECT_NE(a->key, other_image->key);
  EXPECT_NE(a->key, other_sample->key);
  EXPECT_NE(a->key, other_temperature->key);
  EXPECT_EQ(a->key, other_key_env->key);
  EXPECT_EQ(a->json.find("base64"), std::string::npos);  // images by hash only
  ASSERT_EQ(a->images.size(), 1u);
  EXPECT_EQ(a->images[0].bytes, "pixels-1");
  EXPECT_EQ(a->images[0].mime, "image/jpeg");
  // Entries are stored with their images, each image once.
  for (auto* env : {&a, &same, &other_image}) {
    store::CachedResponse e;
    e.key = (*env)->key;
    e.envelope = (*env)->json;
    e.response = "{}";
    e.images = (*env)->images;
    ASSERT_OK((*cache)->Put(e));
  }
  auto stats = (*cache)->Stats();
  EXPECT_EQ(stats->entries, 2);
  EXPECT_EQ(stats->images, 2);
  // The request as sent comes back from the envelope and the image table.
  auto sent = RequestAsSent(a->json, cache->get());
  ASSERT_OK_R(sent);
  EXPECT_EQ((*sent)["messages"], WithImage("pixels-1").messages);
}

TEST(CacheTest, EntriesCountHitsAndPeekDoesNot) {
  testing::TempDir dir;
  auto cache = store::ResponseCache::Open(dir / "c.sqlite", true);
  store::CachedResponse e;
  e.key = "k1";
  e.envelope = "{}";
  e.response = R"({"role":"assistant","content":"hi"})";
  e.usage = {{"prompt_tokens", 3}};
  e.attempts = 2;
  ASSERT_OK((*cache)->Put(e));
  EXPECT_FALSE((*(*cache)->Get("k2")).has_value());
  EXPECT_EQ((*(*cache)->Get("k1"))->hits, 1);
  EXPECT_EQ((*(*cache)->Get("k1", /*peek=*/true))->hits, 1);
  auto hit = (*cache)->Get("k1");
  EXPECT_EQ((*hit)->response, e.response);
  EXPECT_EQ((*hit)->attempts, 2);
  auto stats = (*cache)->Stats();
  EXPECT_EQ(stats->entries, 1);
  EXPECT_EQ(stats->hits, 2);
  EXPECT_EQ(stats->response_bytes, static_cast<int64_t>(e.response.size()));
}

}  // namespace
}  // namespace agnav::vlm
