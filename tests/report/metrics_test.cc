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

// vlnce with exact DTW (the hand-computed values below).
EpisodeMetrics ComputeVlnce(const Trajectory& t, double success_distance_m = 3.0) {
  ScoreOptions o;
  o.success_distance_m = success_distance_m;
  o.dtw = DtwMethod::kExact;
  return Score(t, o);
}

Trajectory Straight(bool stop, double end_distance) {
  // Start 5 m from the goal, four 1 m steps along x; the goal is reached
  // geodesically at `end_distance`; the reference is the same line.
  Trajectory t;
  for (int i = 0; i <= 4; ++i) {
    double d = 5.0 - i * (5.0 - end_distance) / 4;
    t.path.push_back({{double(i), 0, 0}, d, i == 2, i});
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

// Three moves of two sub-steps each: (0,0,0) -> x = 1, 2 -> x = 3, 4 ->
// z = 1, 2 at x = 4, geodesic distances 5; 4.5, 4.0; 2.5, 3.5; 3.2, `last`.
// The last sub-step collided. Reference: x = 0, 2, 4.
Trajectory ThreeMoves(double last, bool stop) {
  Trajectory t;
  t.path = {{{0, 0, 0}, 5.0, false, 0}, {{1, 0, 0}, 4.5, false, 1}, {{2, 0, 0}, 4.0, false, 1},
            {{3, 0, 0}, 2.5, false, 2}, {{4, 0, 0}, 3.5, false, 2}, {{4, 0, 1}, 3.2, false, 3},
            {{4, 0, 2}, last, true, 3}};
  t.called_stop = stop;
  t.steps_taken = 9;
  t.start_distance_m = 5.0;
  t.reference = {{0, 0, 0}, {2, 0, 0}, {4, 0, 0}};
  return t;
}

TEST(MetricsTest, ProtocolsDifferExactlyWhereTheyShould) {
  ScoreOptions vlnce, opennav;
  vlnce.dtw = opennav.dtw = DtwMethod::kExact;
  opennav.protocol = Protocol::kOpenNav;
  // Ending at exactly 3.0 m without STOP: vlnce needs STOP and < 3, opennav
  // neither (<= 3).
  Trajectory a = ThreeMoves(3.0, false);
  EpisodeMetrics v = Score(a, vlnce), o = Score(a, opennav);
  EXPECT_EQ(v.distance_to_goal, 3.0);
  EXPECT_EQ(o.distance_to_goal, 3.0);
  EXPECT_EQ(v.success, 0);
  EXPECT_EQ(o.success, 1);
  EXPECT_EQ(Score(ThreeMoves(3.0, true), vlnce).success, 0);  // strict <, even with STOP
  EXPECT_EQ(Score(ThreeMoves(2.9, true), vlnce).success, 1);
  // STOP called outside 3 m: both fail.
  EXPECT_EQ(Score(ThreeMoves(3.1, true), vlnce).success, 0);
  EXPECT_EQ(Score(ThreeMoves(3.1, true), opennav).success, 0);
  // The final move is left out of opennav's path: TL 4 (x = 0 .. 4) against
  // 6; SPL = 1 x 5 / max(5, 4).
  EXPECT_DOUBLE_EQ(v.path_length, 6.0);
  EXPECT_DOUBLE_EQ(o.path_length, 4.0);
  EXPECT_DOUBLE_EQ(o.spl, 1.0);
  // nDTW: opennav's path x = 0..4 against x = 0, 2, 4 costs 0+1+0+1+0 = 2;
  // vlnce's adds (4,0,1) and (4,0,2) to x = 4: 2 + 1 + 2 = 5.
  EXPECT_NEAR(o.ndtw, std::exp(-2.0 / 9.0), 1e-12);
  EXPECT_NEAR(v.ndtw, std::exp(-5.0 / 9.0), 1e-12);
  EXPECT_NEAR(o.sdtw, o.ndtw, 1e-12);
  EXPECT_EQ(v.sdtw, 0);
  // Steps: low-level actions against moves; collisions: a count against the
  // mean over opennav's sub-steps (the collided one was in the final move).
  EXPECT_EQ(v.steps_taken, 9);
  EXPECT_EQ(o.steps_taken, 3);
  EXPECT_EQ(v.collisions, 1);
  EXPECT_EQ(o.collisions, 0);
  // Oracle success: vlnce sees the 2.5 m mid-move point, opennav only the
  // move endpoints 4.0, 3.5, 3.1.
  Trajectory b = ThreeMoves(3.1, false);
  EXPECT_EQ(Score(b, vlnce).oracle_success, 1);
  EXPECT_EQ(Score(b, opennav).oracle_success, 0);
  // A success distance is a parameter: at 3.5 m opennav's endpoint 3.5 counts.
  opennav.success_distance_m = 3.5;
  EXPECT_EQ(Score(b, opennav).oracle_success, 1);
  EXPECT_EQ(Score(b, opennav).success, 1);
  // A move that ends where it began is no point of D: the agent bumped into
  // a wall in place; NE stays the previous endpoint's.
  Trajectory c = ThreeMoves(3.1, false);
  c.path.push_back({{4, 0, 2}, 3.1, true, 4});
  opennav.success_distance_m = 3.0;
  EXPECT_EQ(Score(c, opennav).steps_taken, 4);
  EXPECT_EQ(Score(c, opennav).distance_to_goal, 3.1);
  EXPECT_DOUBLE_EQ(Score(c, opennav).path_length, 6.0);  // move 3 now counts
  EXPECT_NEAR(Score(c, opennav).collisions, 1.0 / 6, 1e-12);
}

TEST(MetricsTest, ScoreOptionsNameTheirKeys) {
  Json bad = {{"protocol", "habitat"}};
  ConfigReader r(bad, "run.yaml", "metrics");
  auto o = ScoreOptions::FromConfig(&r);
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.status().message().find("opennav"), std::string::npos) << o.status().message();
  Json good = {{"protocol", "opennav"}, {"success_distance_m", 2.5}, {"dtw", "exact"}};
  ConfigReader g(good, "run.yaml", "metrics");
  auto p = ScoreOptions::FromConfig(&g);
  ASSERT_OK_R(p);
  EXPECT_EQ(p->ToJson(), good);
}

}  // namespace
}  // namespace agnav::report
