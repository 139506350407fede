#include "base/sha256.h"

#include "tests/test_util.h"

namespace agnav {
namespace {

TEST(Sha256Test, KnownVectors) {
  EXPECT_EQ(Sha256Hex(std::string_view("")),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex(std::string_view("abc")),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  Sha256 h;  // streaming equals one-shot
  h.Update("a");
  h.Update("bc");
  EXPECT_EQ(h.FinishHex(), Sha256Hex(std::string_view("abc")));
}

TEST(Sha256Test, SharedFileMatchesItsProvenance) {
  // shared/data/README.md lists this digest for simple_room.glb.
  auto sha = Sha256File(testing::SharedData("scenes/habitat_simple_room/simple_room.glb"));
  ASSERT_OK_R(sha);
  EXPECT_EQ(*sha, "8ff7ad895a5cd62780f2950955966804e0acf00de1d469f51e91de3a5aefce20");
  EXPECT_FALSE(Sha256File("/nonexistent/file").ok());
}

}  // namespace
}  // namespace agnav
