#include "report/export.h"

#include <cmath>

#include "base/geometry.h"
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
  ASSIGN_OR_RETURN(auto store, store::RunStore::OpenReadOnly(run_sqlite));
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
      out += line.dump() + "\n";
    }
    return out;
  }
  Json all = Json::object();
  for (const store::RunEpisode& e : episodes) {
    if (e.status != store::kEpisodeDone) continue;
    ASSIGN_OR_RETURN(std::vector<store::StepRecord> steps, store->LoadSteps(e.episode_id));
    Json states = Json::array();
    double yaw = steps.empty() ? 0.0 : steps[0].pose_before.value("yaw", 0.0);
    states.push_back(
        {{"position", e.info.value("start", Vec3{})}, {"heading", Heading(yaw)}, {"stop", false}});
    for (const store::StepRecord& s : steps) {
      // A move turns first, then walks: its sub-steps share the new heading.
      yaw = s.pose_after.value("yaw", yaw);
      for (const Json& p : s.path) {
        states.push_back(
            {{"position", Vec3{p[0].get<double>(), p[1].get<double>(), p[2].get<double>()}},
             {"heading", Heading(yaw)},
             {"stop", false}});
      }
    }
    const bool stopped = e.metrics.is_object()
                             ? e.metrics.value("called_stop", e.end_reason == "stop")
                             : e.end_reason == "stop";
    if (stopped) states.back()["stop"] = true;
    all[std::to_string(e.episode_id)] = states;
  }
  return all.dump() + "\n";
}

}  // namespace agnav::report
