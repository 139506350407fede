#include "report/dtw.h"

#include <cmath>

#include "base/config.h"
#include "base/file.h"
#include "tests/test_util.h"

namespace agnav::report {
namespace {

std::vector<Vec3> Points(const Json& a) {
  std::vector<Vec3> out;
  for (const Json& p : a)
    out.push_back({p[0].get<double>(), p[1].get<double>(), p[2].get<double>()});
  return out;
}

// Every case of the shared reference vectors: the Python fastdtw package's
// value (radius 1) and plain DTW, 60 walks, noisy copies and R2R paths; ten
// of them turn back, where FastDTW exceeds exact DTW.
TEST(DtwTest, FastAndExactAgreeWithTheReferenceVectors) {
  auto text = ReadFile(testing::SourcePath("../shared/reference/dtw_vectors.json"));
  ASSERT_OK_R(text);
  Json doc = Json::parse(*text);
  int cases = 0, approximate = 0;
  for (const Json& c : doc["cases"]) {
    const auto a = Points(c["a"]), b = Points(c["b"]);
    const double fast = c["fastdtw_r1"].get<double>(), exact = c["exact"].get<double>();
    EXPECT_NEAR(FastDtw(a, b, 1), fast, 1e-9 * fast)
        << "case " << cases << " (" << c["kind"] << ")";
    EXPECT_NEAR(Dtw(a, b), exact, 1e-9 * exact) << "case " << cases;
    EXPECT_NEAR(DtwBy(DtwMethod::kFast, a, b), fast, 1e-9 * fast);
    approximate += std::abs(fast - exact) > 1e-9 * exact;
    ++cases;
  }
  EXPECT_EQ(cases, 60);
  EXPECT_EQ(approximate, 10);  // the cases that tell the two apart
}

TEST(DtwTest, ByHand) {
  // a = (0, 1, 2) on x, b = (0, 2): exact warps 1 to either end for a cost of 1.
  std::vector<Vec3> a = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, b = {{0, 0, 0}, {2, 0, 0}};
  EXPECT_DOUBLE_EQ(Dtw(a, b), 1.0);
  EXPECT_DOUBLE_EQ(FastDtw(a, b), 1.0);  // shorter than radius + 2: plain DTW
  EXPECT_DOUBLE_EQ(Dtw(a, a), 0.0);
  EXPECT_DOUBLE_EQ(FastDtw(a, a), 0.0);
  EXPECT_TRUE(std::isinf(Dtw({}, a)));
  EXPECT_TRUE(std::isinf(FastDtw(a, {})));
  // Identical long paths warp along the diagonal at every level: cost 0.
  std::vector<Vec3> line;
  for (int i = 0; i < 37; ++i) line.push_back({0.25 * i, 0, 0});
  EXPECT_DOUBLE_EQ(FastDtw(line, line), 0.0);
  // A path against itself shifted up by 1 m: every pair costs 1 on the diagonal.
  std::vector<Vec3> up = line;
  for (Vec3& p : up) p[1] = 1;
  EXPECT_DOUBLE_EQ(Dtw(line, up), 37.0);
  EXPECT_DOUBLE_EQ(FastDtw(line, up), 37.0);
}

TEST(DtwTest, MethodNames) {
  EXPECT_EQ(*ParseDtwMethod("fast"), DtwMethod::kFast);
  EXPECT_EQ(*ParseDtwMethod("exact"), DtwMethod::kExact);
  EXPECT_FALSE(ParseDtwMethod("fastdtw").ok());
  EXPECT_STREQ(DtwMethodName(DtwMethod::kExact), "exact");
}

}  // namespace
}  // namespace agnav::report
