#include "base/file.h"

#include <filesystem>

#include "tests/test_util.h"

namespace agnav {
namespace {

int CountFiles(const std::string& dir) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

TEST(FileTest, AtomicWriteReplacesAndLeavesNoTemp) {
  testing::TempDir dir;
  std::string p = dir / "x.bin";
  ASSERT_OK(WriteFileAtomic(p, std::string("first")));
  ASSERT_OK(WriteFileAtomic(p, std::string("second")));
  EXPECT_EQ(*ReadFile(p), "second");
  EXPECT_EQ(CountFiles(dir.path()), 1);
  // A directory that does not exist: error names the file, nothing is created.
  Status s = WriteFileAtomic(dir / "missing/x.bin", std::string("x"));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("missing/x.bin"), std::string::npos);
}

TEST(FileTest, GzipRoundTripIsDeterministic) {
  testing::TempDir dir;
  std::string text(100000, 'a');
  for (size_t i = 0; i < text.size(); i += 7) text[i] = char('a' + i % 26);
  ASSERT_OK(WriteGzipFileAtomic(dir / "a.gz", text));
  ASSERT_OK(WriteGzipFileAtomic(dir / "b.gz", text));
  EXPECT_EQ(*ReadFile(dir / "a.gz"), *ReadFile(dir / "b.gz"));
  EXPECT_EQ(*ReadGzipFile(dir / "a.gz"), text);
}

TEST(FileTest, TruncatedAndCorruptGzipAreRefused) {
  testing::TempDir dir;
  std::string full = *ReadFile(testing::SharedData("r2r_ce/OpenNav_R2R-CE_100_bertidx.json.gz"));
  ASSERT_OK(WriteFileAtomic(dir / "t.json.gz", full.substr(0, full.size() / 2)));
  auto t = ReadGzipFile(dir / "t.json.gz");
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("t.json.gz: truncated gzip stream"), std::string::npos)
      << t.status().message();
  std::string corrupt = full;
  corrupt[corrupt.size() / 2] ^= 0x55;
  ASSERT_OK(WriteFileAtomic(dir / "c.json.gz", corrupt));
  auto c = ReadGzipFile(dir / "c.json.gz");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("c.json.gz"), std::string::npos);
  ASSERT_OK(WriteFileAtomic(dir / "plain.json", std::string("{}")));
  EXPECT_FALSE(ReadGzipFile(dir / "plain.json").ok());
  EXPECT_EQ(*ReadGzipFile(dir / "plain.json", /*allow_plain=*/true), "{}");
}

}  // namespace
}  // namespace agnav

namespace agnav {
namespace {

int OpenDescriptors() {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/fd")) n += !e.is_directory();
  return n;
}

// Regression: a failed fsync leaked the descriptor (the close was skipped).
// Each injected fault leaves the old file, no temp file and no descriptor.
TEST(FileTest, InjectedFaultsLeaveTheOldFileAndNoDescriptor) {
  testing::TempDir dir;
  const std::string p = dir / "x.bin";
  ASSERT_OK(WriteFileAtomic(p, std::string("old")));
  const int fds = OpenDescriptors();
  SetFileFaults({.fail_fsyncs = 1});
  Status s = WriteFileAtomic(p, std::string("new"));
  EXPECT_NE(s.message().find("fsync failed"), std::string::npos) << s.ToString();
  SetFileFaults({.fail_renames = 1});
  s = WriteFileAtomic(p, std::string("new"));
  EXPECT_NE(s.message().find("rename failed"), std::string::npos) << s.ToString();
  SetFileFaults({.writes_before_full = 0});
  s = WriteFileAtomic(p, std::string("new"));
  EXPECT_NE(s.message().find("disk full: free space and rerun to resume"), std::string::npos)
      << s.ToString();
  SetFileFaults({});
  EXPECT_EQ(*ReadFile(p), "old");
  EXPECT_EQ(CountFiles(dir.path()), 1);
  EXPECT_EQ(OpenDescriptors(), fds);
  // A directory's fsync failing after the rename is reported, not hidden.
  SetFileFaults({.fail_fsyncs = 2});  // the file's, then the directory's
  s = WriteFileAtomic(p, std::string("newer"));
  SetFileFaults({});
  EXPECT_FALSE(s.ok());
  ASSERT_OK(RenameDurably(p, dir / "y.bin"));
  EXPECT_TRUE(FileExists(dir / "y.bin"));
}

}  // namespace
}  // namespace agnav
