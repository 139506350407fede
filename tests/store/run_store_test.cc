#include "store/run_store.h"

#include "tests/test_util.h"

namespace agnav::store {
namespace {

std::vector<RunEpisode> Episodes(std::vector<int64_t> ids) {
  std::vector<RunEpisode> out;
  for (int64_t id : ids) out.push_back({id, "scene"});
  return out;
}

// Reopening a run with another config or episode set is refused, naming
// what differs; readers open it read-only and see what the writer committed.
TEST(RunStoreTest, IdentityIsCheckedAndTheRefusalNamesTheDifference) {
  testing::TempDir dir;
  const std::string path = dir / "run.sqlite";
  Json config = {{"sim", {{"views", 4}, {"width", 512}}}, {"policy", {{"model", "a"}}}};
  {
    auto s = RunStore::Open(path, true);
    ASSERT_OK_R(s);
    ASSERT_OK((*s)->Initialise(config, "sha-1", Episodes({1, 2, 3})));
    ASSERT_OK((*s)->Initialise(config, "sha-1", Episodes({3, 2, 1})));  // same set: fine
  }
  auto s = RunStore::Open(path, false);
  ASSERT_OK_R(s);
  Json other = config;
  other["sim"]["width"] = 256;
  other["policy"].erase("model");
  Status st = (*s)->Initialise(other, "sha-2", Episodes({1, 2, 3}));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("policy.model: \"a\" -> (none); sim.width: 512 -> 256"),
            std::string::npos)
      << st.message();
  st = (*s)->Initialise(config, "sha-1", Episodes({2, 3, 4, 5}));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("another episode set (2 new: 4, 5; 1 gone: 1)"), std::string::npos)
      << st.message();
  auto reader = RunStore::OpenReadOnly(path);
  ASSERT_OK_R(reader);
  auto eps = (*reader)->Episodes();
  ASSERT_OK_R(eps);
  EXPECT_EQ(eps->size(), 3u);
  EXPECT_FALSE(RunStore::OpenReadOnly(dir / "missing.sqlite").ok());
}

}  // namespace
}  // namespace agnav::store
