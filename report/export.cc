#include "report/export.h"

#include <algorithm>
#include <cmath>

#include "base/geometry.h"
#include "base/json.h"
#include "report/rescore.h"
#include "store/run_store.h"

namespace agnav::report {

Result<ExportFormat> ParseExportFormat(const std::string& name) {
  if (name == "vlnce") return ExportFormat::kVlnce;
  if (name == "jsonl") return ExportFormat::kJsonl;
  return Status::InvalidArgument("format must be vlnce or jsonl, not '" + name + "'");
}

namespace {

double Heading(double yaw) {
  double h = std::fmod(yaw, 2 * M_PI);
  return h < 0 ? h + 2 * M_PI : h;
}

}  // namespace

Result<std::string> ExportRun(const std::string& run_sqlite, ExportFormat format) {
  ASSIGN_OR_RETURN(auto store, OpenRun(run_sqlite));
  ASSIGN_OR_RETURN(std::vector<store::RunEpisode> episodes, store->Episodes());
  if (format == ExportFormat::kJsonl) {
    std::string out;
    for (const store::RunEpisode& e : episodes) {
      Json line = {{"episode_id", e.episode_id},
                   {"scene_id", e.scene_id},
                   {"status", e.status},
                   {"end_reason", e.end_reason},
                   {"metrics", e.metrics}};
      if (!e.error.empty()) line["error"] = e.error;
      out += DumpJson(line) + "\n";  // a stored error from an older build may hold any byte
    }
    return out;
  }
  Json all = Json::object();
  for (const store::RunEpisode& e : episodes) {
    if (e.status != store::kEpisodeDone) continue;
    ASSIGN_OR_RETURN(std::vector<store::StepRecord> steps, store->LoadSteps(e.episode_id));
    const bool stopped = e.metrics.is_object()
                             ? e.metrics.value("called_stop", e.end_reason == "stop")
                             : e.end_reason == "stop";
    // One state per low-level action, as VLN-CE's inference writes them: a
    // move's turns (15 degrees each, in place), then its forward sub-steps,
    // and STOP last.
    Json states = Json::array();
    Vec3 at = e.info.value("start", Vec3(Vec3::Zero()));
    double yaw = steps.empty() ? 0.0 : steps[0].pose_before.value("yaw", 0.0);
    auto state = [&](const Vec3& p, double heading) {
      states.push_back({{"position", p}, {"heading", Heading(heading)}, {"stop", false}});
    };
    state(at, yaw);
    int actions_before = 0;
    for (size_t k = 0; k < steps.size(); ++k) {
      const store::StepRecord& s = steps[k];
      const bool last = k + 1 == steps.size();
      const double after = s.pose_after.value("yaw", yaw);
      // rec.actions is the episode's running total at the end of the step.
      const int actions = s.actions - actions_before;
      actions_before = s.actions;
      const int turns =
          std::max(0, actions - static_cast<int>(s.path.size()) - (last && stopped ? 1 : 0));
      const double turn = turns > 0 ? std::remainder(after - yaw, 2 * M_PI) / turns : 0.0;
      for (int t = 1; t <= turns; ++t) state(at, yaw + turn * t);
      yaw = after;
      for (const Json& p : s.path) {
        at = {p[0].get<double>(), p[1].get<double>(), p[2].get<double>()};
        state(at, yaw);
      }
    }
    if (stopped) {
      state(at, yaw);
      states.back()["stop"] = true;
    }
    all[std::to_string(e.episode_id)] = states;
  }
  return DumpJson(all) + "\n";
}

}  // namespace agnav::report
