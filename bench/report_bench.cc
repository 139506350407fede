#include "bench/report_bench.h"

#include <cmath>
#include <filesystem>
#include <random>

#include "base/clock.h"
#include "report/rescore.h"
#include "report/stats.h"
#include "store/run_store.h"

namespace agnav::bench {

Result<Json> BenchReport(const BenchReportOptions& o) {
  if (o.episodes < 1 || o.steps < 1 || o.points_per_step < 1) {
    return Status::InvalidArgument("bench report: episodes, steps and points must be >= 1");
  }
  const std::string dir = o.work + "/report";
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir, ec);
  const std::string path = dir + "/run.sqlite";
  // A run of random walks with a reference path of about the same length.
  Stopwatch write;
  {
    ASSIGN_OR_RETURN(auto store, store::RunStore::Open(path, true));
    std::vector<store::RunEpisode> manifest(o.episodes);
    for (int e = 0; e < o.episodes; ++e) manifest[e] = {e + 1, "synth", store::kEpisodePending};
    RETURN_IF_ERROR(store->Initialise(Json{{"bench", "report"}}, "bench", manifest));
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> turn(-0.6, 0.6);
    for (int e = 0; e < o.episodes; ++e) {
      Vec3 at{0, 0, 0};
      double yaw = 0, goal_distance = 8;
      Json reference = Json::array();
      for (int k = 0; k <= o.steps * o.points_per_step / 2; ++k) {
        reference.push_back(Vec3{0.1 * k, 0, -0.5 * k});
      }
      Json info = {{"start", at}, {"start_distance_m", goal_distance}, {"reference", reference}};
      RETURN_IF_ERROR(store->BeginEpisode(e + 1, info));
      for (int s = 0; s < o.steps; ++s) {
        store::StepRecord rec;
        rec.episode_id = e + 1;
        rec.step = s;
        rec.pose_before = {{"position", at}, {"yaw", yaw}};
        yaw += turn(rng);
        for (int p = 0; p < o.points_per_step; ++p) {
          at = {at[0] - 0.25 * std::sin(yaw), 0, at[2] - 0.25 * std::cos(yaw)};
          goal_distance = std::max(0.0, goal_distance - 0.2);
          rec.path.push_back({at[0], at[1], at[2], goal_distance, false});
        }
        rec.pose_after = {{"position", at}, {"yaw", yaw}};
        rec.actions = 1 + o.points_per_step;
        RETURN_IF_ERROR(store->CommitStep(rec));
      }
      store::RunEpisode done{e + 1, "synth", store::kEpisodeDone, "stop"};
      done.info = info;
      done.metrics = {{"actions", o.steps * (1 + o.points_per_step) + 1}, {"called_stop", true}};
      RETURN_IF_ERROR(store->FinishEpisode(done));
    }
  }
  const double write_s = write.Seconds();
  // Reading alone: every episode and its steps, as Rescore reads them.
  Stopwatch read;
  int64_t points = 0;
  {
    ASSIGN_OR_RETURN(auto store, store::RunStore::OpenReadOnly(path));
    ASSIGN_OR_RETURN(auto episodes, store->Episodes());
    for (const auto& e : episodes) {
      ASSIGN_OR_RETURN(auto steps, store->LoadSteps(e.episode_id));
      for (const auto& s : steps) points += static_cast<int64_t>(s.path.size());
    }
  }
  const double read_s = read.Seconds();
  report::ScoreOptions fast, exact;
  exact.dtw = report::DtwMethod::kExact;
  Stopwatch rescore;
  ASSIGN_OR_RETURN(report::RescoredRun r, report::Rescore(path, fast));
  const double rescore_s = rescore.Seconds();
  Stopwatch rescore_exact;
  ASSIGN_OR_RETURN(report::RescoredRun r_exact, report::Rescore(path, exact));
  const double rescore_exact_s = rescore_exact.Seconds();
  if (r.episodes.size() != static_cast<size_t>(o.episodes)) {
    return Status::Internal("bench report: rescored " + std::to_string(r.episodes.size()) + " of " +
                            std::to_string(o.episodes) + " episodes");
  }
  // The 95% intervals of every interval metric at the default 10,000
  // resamples, and a paired comparison of the run with its exact-DTW self.
  ASSIGN_OR_RETURN(report::EpisodeMetricsById fast_by_id,
                   report::EpisodeMetricsOf(r.episodes, path));
  ASSIGN_OR_RETURN(report::EpisodeMetricsById exact_by_id,
                   report::EpisodeMetricsOf(r_exact.episodes, path));
  report::BootstrapOptions bootstrap;
  Stopwatch intervals;
  const Json ci = report::AggregateIntervals(fast_by_id, bootstrap);
  const double intervals_s = intervals.Seconds();
  Stopwatch compare;
  ASSIGN_OR_RETURN(report::Comparison paired,
                   report::ComparePaired(fast_by_id, exact_by_id, bootstrap));
  const double compare_s = compare.Seconds();
  return Json{{"benchmark", "report"},
              {"episodes", o.episodes},
              {"points", points},
              {"write_s", write_s},
              {"read_s", read_s},
              {"rescore_s", rescore_s},
              {"rescore_exact_s", rescore_exact_s},
              {"episodes_per_s", o.episodes / rescore_s},
              {"rescore_over_read", rescore_s / read_s},
              {"rescore_exact_over_read", rescore_exact_s / read_s},
              {"intervals_s", intervals_s},
              {"intervals_over_rescore", intervals_s / rescore_s},
              {"compare_s", compare_s},
              {"bootstrap_resamples", bootstrap.resamples},
              {"aggregate", r.aggregate},
              {"aggregate_ci95", ci},
              {"ndtw_fast_vs_exact", paired.metrics.at("ndtw").ToJson()}};
}

}  // namespace agnav::bench
