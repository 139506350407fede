// Hostile files, as a user would hand them to agnav: each is refused with a
// message naming what is wrong, in bounded memory, and nothing is changed.
#include <zlib.h>

#include <nlohmann/json.hpp>

#include <filesystem>

#include "base/file.h"
#include "store/dataset.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using testing::RunAgnavArgs;

constexpr const char* kOpenNavEpisodes = "r2r_ce/OpenNav_R2R-CE_100_bertidx.json.gz";

Json RealEpisodes() { return Json::parse(*ReadGzipFile(testing::SharedData(kOpenNavEpisodes))); }

// Writes `head`, `pad` bytes of `fill`, then `tail` as one gzip file,
// streaming the padding (nothing that large is held).
void WriteGzPadded(const std::string& path, const std::string& head, size_t pad, char fill,
                   const std::string& tail) {
  gzFile f = gzopen(path.c_str(), "wb1");
  ASSERT_NE(f, nullptr);
  gzwrite(f, head.data(), static_cast<unsigned>(head.size()));
  const std::string chunk(1 << 20, fill);
  for (size_t done = 0; done < pad; done += chunk.size()) {
    gzwrite(f, chunk.data(), static_cast<unsigned>(std::min(chunk.size(), pad - done)));
  }
  gzwrite(f, tail.data(), static_cast<unsigned>(tail.size()));
  gzclose(f);
}

size_t SplitSize(const std::string& dataset, const std::string& split) {
  auto ds = store::Dataset::Open(dataset, false);
  EXPECT_TRUE(ds.ok()) << ds.status().ToString();
  auto eps = (*ds)->LoadEpisodes(split);
  EXPECT_TRUE(eps.ok());
  return eps->size();
}

class BadFilesTest : public ::testing::Test {
 protected:
  testing::RunResult Ingest(const std::string& file, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"ingest",     "episodes",  file,       "--split",
                                     "val_unseen", "--dataset", dir_ / "ds"};
    args.insert(args.end(), extra.begin(), extra.end());
    return RunAgnavArgs(args);
  }
  std::string WriteGz(const std::string& name, const Json& j) {
    const std::string path = dir_ / name;
    EXPECT_TRUE(WriteGzipFileAtomic(path, j.dump()).ok());
    return path;
  }
  testing::TempDir dir_;
};

TEST_F(BadFilesTest, AnEmptyListOrADroppedEpisodeIsRefusedUnlessReplace) {
  ASSERT_EQ(Ingest(testing::SharedData(kOpenNavEpisodes)).exit_code, 0);
  auto empty = Ingest(WriteGz("empty.json.gz", {{"episodes", Json::array()}}));
  EXPECT_EQ(empty.exit_code, 1);
  EXPECT_NE(empty.err.find("empty.json.gz: lists no episodes; nothing was written (pass "
                           "--replace"),
            std::string::npos)
      << empty.err;
  EXPECT_EQ(SplitSize(dir_ / "ds", "val_unseen"), 100u);
  Json fewer = RealEpisodes();
  fewer["episodes"].erase(fewer["episodes"].begin() + 3);
  auto dropped = Ingest(WriteGz("fewer.json.gz", fewer));
  EXPECT_EQ(dropped.exit_code, 1);
  EXPECT_NE(dropped.err.find("would drop 1 of the 100 episodes split val_unseen holds (40)"),
            std::string::npos)
      << dropped.err;
  EXPECT_EQ(SplitSize(dir_ / "ds", "val_unseen"), 100u);
  EXPECT_EQ(Ingest(dir_ / "fewer.json.gz", {"--replace"}).exit_code, 0);
  EXPECT_EQ(SplitSize(dir_ / "ds", "val_unseen"), 99u);
}

// An id of 2^63 would wrap to -2^63: refused, and a dataset that did not
// exist is not created.
TEST_F(BadFilesTest, AnIdOutsideInt64IsRefusedAndNothingIsCreated) {
  std::string text = RealEpisodes().dump();
  const std::string first = "\"episode_id\":7,";
  ASSERT_NE(text.find(first), std::string::npos);
  text.replace(text.find(first), first.size(), "\"episode_id\":9223372036854775808,");
  ASSERT_TRUE(WriteGzipFileAtomic(dir_ / "big.json.gz", text).ok());
  auto r = Ingest(dir_ / "big.json.gz");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("not an integer within int64"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "ds"));
  Json dup = RealEpisodes();
  dup["episodes"][5]["episode_id"] = dup["episodes"][2]["episode_id"];
  auto d = Ingest(WriteGz("dup.json.gz", dup));
  EXPECT_EQ(d.exit_code, 1);
  EXPECT_NE(d.err.find("dup.json.gz: /episodes/5: duplicate episode_id 13 (first at /episodes/2)"),
            std::string::npos)
      << d.err;
  EXPECT_FALSE(fs::exists(dir_ / "ds"));
}

// 600 MB of whitespace inside a valid document (a few hundred KB gzipped):
// streamed, so it ingests in bounded memory; past --max-json-mb it is refused.
TEST_F(BadFilesTest, AWhitespaceBombIsStreamedAndRefusedPastTheCap) {
  const std::string text = RealEpisodes().dump();
  const size_t open = text.find('[') + 1;
  WriteGzPadded(dir_ / "padded.json.gz", text.substr(0, open), size_t(600) << 20, ' ',
                text.substr(open));
  std::fprintf(stderr, "padded.json.gz: %llu bytes gzipped\n",
               (unsigned long long)*FileSize(dir_ / "padded.json.gz"));
  auto refused = Ingest(dir_ / "padded.json.gz", {"--max-json-mb", "256"});
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("inflates to more than 256 MB; refused (--max-json-mb raises the "
                             "cap)"),
            std::string::npos)
      << refused.err;
  EXPECT_LT(refused.peak_rss_mb, 512);
  EXPECT_FALSE(fs::exists(dir_ / "ds"));
  auto taken = Ingest(dir_ / "padded.json.gz");
  EXPECT_EQ(taken.exit_code, 0) << taken.err;
  EXPECT_LT(taken.peak_rss_mb, 512);
  EXPECT_EQ(SplitSize(dir_ / "ds", "val_unseen"), 100u);
  std::fprintf(stderr,
               "600 MB whitespace bomb: refused at 256 MB in %.1f s, %.0f MB peak; ingested in "
               "%.1f s, %.0f MB peak\n",
               refused.seconds, refused.peak_rss_mb, taken.seconds, taken.peak_rss_mb);
}

TEST_F(BadFilesTest, ABombOfZerosIsRefusedAtItsFirstByte) {
  WriteGzPadded(dir_ / "zeros.json.gz", "", size_t(1) << 30, '\0', "");
  auto r = Ingest(dir_ / "zeros.json.gz");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("zeros.json.gz: invalid JSON at byte 1"), std::string::npos) << r.err;
  EXPECT_LT(r.peak_rss_mb, 512);
  EXPECT_LT(r.seconds, 10);
  std::fprintf(stderr, "1 GB of zeros: refused in %.2f s, %.0f MB peak\n", r.seconds,
               r.peak_rss_mb);
}

// "Billion laughs" under an unknown key: 1.3 KB that expands to 10^9 values.
TEST_F(BadFilesTest, AYamlAliasBombIsRefusedBeforeItExpands) {
  std::string yaml =
      "dataset: ds\nrun_dir: run\nlol0: &l0 [lol, lol, lol, lol, lol, lol, lol, "
      "lol, lol, lol]\n";
  for (int i = 1; i < 9; ++i) {
    yaml += "lol" + std::to_string(i) + ": &l" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) yaml += (k ? ", *l" : "*l") + std::to_string(i - 1);
    yaml += "]\n";
  }
  ASSERT_TRUE(WriteFileAtomic(dir_ / "bomb.yaml", yaml).ok());
  auto r = RunAgnavArgs({"run", dir_ / "bomb.yaml", "--plan"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("bomb.yaml: more than 100000 values once its aliases are expanded"),
            std::string::npos)
      << r.err;
  EXPECT_LT(r.peak_rss_mb, 200);
  std::fprintf(stderr, "alias bomb (%zu bytes): refused in %.2f s, %.0f MB peak\n", yaml.size(),
               r.seconds, r.peak_rss_mb);
  // A config over 1 MB is not read at all.
  ASSERT_TRUE(
      WriteFileAtomic(dir_ / "huge.yaml", "dataset: \"" + std::string(2 << 20, 'x') + "\"\n").ok());
  auto huge = RunAgnavArgs({"run", dir_ / "huge.yaml", "--plan"});
  EXPECT_EQ(huge.exit_code, 1);
  EXPECT_NE(huge.err.find("a config may hold at most 1048576 (1 MB)"), std::string::npos)
      << huge.err;
}

TEST_F(BadFilesTest, AnObservationTooLargeForMemoryIsRefusedWithTheCap) {
  ASSERT_TRUE(WriteFileAtomic(dir_ / "big.yaml",
                              "dataset: ds\nrun_dir: run\nsim: {views: 36, width: 8192, height: "
                              "8192}\npolicy: {type: oracle}\n")
                  .ok());
  auto r = RunAgnavArgs({"run", dir_ / "big.yaml", "--plan"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("views x width x height is 36 x 8192 x 8192 = 2415 Mpixel; at most 67 "
                       "Mpixel"),
            std::string::npos)
      << r.err;
}

}  // namespace
}  // namespace agnav
