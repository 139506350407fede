#include "report/metrics.h"

#include <cmath>

#include "tests/test_util.h"

namespace agnav::report {
namespace {

TEST(MetricsTest, DtwByHand) {
  // a = (0,0,0), (1,0,0), (2,0,0); b = (0,0,0), (2,0,0).
  // Best warping: a0-b0 (0), a1-b0 or a1-b1 (1), a2-b1 (0): DTW = 1.
  std::vector<Vec3> a = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, b = {{0, 0, 0}, {2, 0, 0}};
  EXPECT_DOUBLE_EQ(Dtw(a, b), 1.0);
  EXPECT_DOUBLE_EQ(Dtw(a, a), 0.0);
  // A path offset by 0.5 m in y: every pair costs 0.5, three pairs.
  std::vector<Vec3> c = {{0, 0.5, 0}, {1, 0.5, 0}, {2, 0.5, 0}};
  EXPECT_DOUBLE_EQ(Dtw(a, c), 1.5);
  EXPECT_TRUE(std::isinf(Dtw({}, a)));
}

Trajectory Straight(bool stop, double end_distance) {
  // Start 5 m from the goal, four 1 m steps along x; the goal is reached
  // geodesically at `end_distance`; the reference is the same line.
  Trajectory t;
  for (int i = 0; i <= 4; ++i) {
    double d = 5.0 - i * (5.0 - end_distance) / 4;
    t.path.push_back({{double(i), 0, 0}, d, i == 2});
  }
  t.called_stop = stop;
  t.steps_taken = 5;
  t.start_distance_m = 5.0;
  t.reference = {{0, 0, 0}, {2, 0, 0}, {4, 0, 0}};
  return t;
}

TEST(MetricsTest, VlnceByHand) {
  EpisodeMetrics m = ComputeVlnce(Straight(true, 1.0));
  EXPECT_DOUBLE_EQ(m.distance_to_goal, 1.0);
  EXPECT_EQ(m.success, 1);
  EXPECT_EQ(m.oracle_success, 1);
  EXPECT_DOUBLE_EQ(m.path_length, 4.0);
  EXPECT_DOUBLE_EQ(m.spl, 5.0 / 5.0);  // d0 = 5 >= TL = 4
  // DTW(path, ref): 0 + 1 + 0 + 1 + 0 = 2 (x = 1 and x = 3 each 1 m from a
  // reference point); nDTW = exp(-2 / (3 * 3)).
  EXPECT_NEAR(m.ndtw, std::exp(-2.0 / 9.0), 1e-12);
  EXPECT_NEAR(m.sdtw, m.ndtw, 1e-12);
  EXPECT_EQ(m.collisions, 1);
  EXPECT_EQ(m.steps_taken, 5);
  // No STOP: no success (vlnce requires it), OSR unchanged.
  EpisodeMetrics n = ComputeVlnce(Straight(false, 1.0));
  EXPECT_EQ(n.success, 0);
  EXPECT_EQ(n.spl, 0);
  EXPECT_EQ(n.sdtw, 0);
  EXPECT_EQ(n.oracle_success, 1);
  // Strict <: ending exactly at 3.0 m fails.
  EXPECT_EQ(ComputeVlnce(Straight(true, 3.0)).success, 0);
  // A longer path than d0 lowers SPL: d0 = 2 < TL = 4 gives 0.5.
  Trajectory t = Straight(true, 1.0);
  t.start_distance_m = 2.0;
  EXPECT_DOUBLE_EQ(ComputeVlnce(t).spl, 0.5);
}

TEST(MetricsTest, AggregateNamesTheCountAndKeepsNaN) {
  EpisodeMetrics a = ComputeVlnce(Straight(true, 1.0)), b = ComputeVlnce(Straight(false, 4.0));
  Json agg = Aggregate({a, b});
  EXPECT_EQ(agg["episodes"], 2);
  EXPECT_DOUBLE_EQ(agg["success"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(agg["distance_to_goal"].get<double>(), 2.5);
  b.ndtw = NAN;
  EXPECT_TRUE(Aggregate({a, b})["ndtw"].is_null());  // never swallowed
  EpisodeMetrics back = EpisodeMetrics::FromJson(a.ToJson());
  EXPECT_EQ(back.ToJson(), a.ToJson());
  EXPECT_TRUE(std::isnan(EpisodeMetrics::FromJson(Json::object()).spl));
}

}  // namespace
}  // namespace agnav::report
