// The metrics from Python: dtw and score, with agnav rescore's code
// (report/), geodesic distances from the episode's Simulator.
#include "python/binding.h"

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "report/dtw.h"
#include "report/metrics.h"

namespace agnav::python {
namespace {

// A metric as Python has it: NaN and inf stay floats (JSON would make them None).
py::dict MetricsDict(const report::EpisodeMetrics& m) {
  py::dict d;
  d["distance_to_goal"] = m.distance_to_goal;
  d["success"] = m.success;
  d["oracle_success"] = m.oracle_success;
  d["spl"] = m.spl;
  d["ndtw"] = m.ndtw;
  d["sdtw"] = m.sdtw;
  d["path_length"] = m.path_length;
  d["steps_taken"] = m.steps_taken;
  d["collisions"] = m.collisions;
  return d;
}

// The reference nDTW is measured against: the gt locations, or the
// episode's sparse reference_path, as `reference` says ("auto": gt when the
// episode has it, else reference_path with a warning).
std::vector<Vec3> ReferenceOf(const py::dict& episode, const std::string& reference) {
  const bool has_gt = episode.contains("gt");
  std::string use = reference;
  if (reference == "auto") {
    use = has_gt ? "gt" : "reference_path";
    if (!has_gt) {
      PyErr_WarnEx(PyExc_UserWarning,
                   "the episode has no gt (ingest its *_gt.json.gz): nDTW and SDTW are measured "
                   "against the sparse reference_path (pass reference='reference_path' to say so)",
                   1);
    }
  } else if (reference == "gt" && !has_gt) {
    throw py::value_error("reference='gt' but the episode has no gt (ingest its *_gt.json.gz)");
  } else if (reference != "gt" && reference != "reference_path") {
    throw py::value_error("reference must be 'auto', 'gt' or 'reference_path', not '" + reference +
                          "'");
  }
  const py::handle points =
      use == "gt" ? py::handle(episode["gt"]["locations"]) : py::handle(episode["reference_path"]);
  std::vector<Vec3> out;
  for (const py::handle& p : points) out.push_back(ToVec3(p, "reference point"));
  return out;
}

py::dict Score(const py::dict& episode, const PointsArg& path, bool stopped,
               const std::string& protocol, Simulator& sim, double success_distance_m,
               const std::string& dtw, std::optional<std::vector<int>> moves,
               std::optional<int> actions, std::optional<std::vector<bool>> collided,
               const std::string& reference) {
  report::ScoreOptions o;
  o.protocol = Take(report::ParseProtocol(protocol));
  o.success_distance_m = success_distance_m;
  o.dtw = Take(report::ParseDtwMethod(dtw));
  if (Status s = o.Validate(); !s.ok()) Raise(s);
  const std::vector<Vec3> points = ToVec3s(path, "path point");
  if (points.empty()) throw py::value_error("path must hold at least the start position");
  std::vector<int> move_of;
  if (moves) {
    move_of = std::move(*moves);
    if (move_of.size() != points.size()) {
      throw py::value_error("moves must give a move number for every path point (0 for the start)");
    }
  } else {
    for (size_t i = 0; i < points.size(); ++i) move_of.push_back(static_cast<int>(i));
  }
  std::vector<bool> hit(points.size(), false);
  if (collided) {
    hit = std::move(*collided);
    if (hit.size() != points.size()) {
      throw py::value_error("collided must give a flag for every path point (False for the start)");
    }
  }
  std::vector<Vec3> goals;
  for (const py::handle& g : episode["goals"]) goals.push_back(ToVec3(g["position"], "goal"));
  if (goals.empty()) throw py::value_error("the episode has no goals");
  const std::vector<double> d = sim.GoalDistances(points, goals);
  report::Trajectory t;
  for (size_t i = 0; i < points.size(); ++i) {
    t.path.push_back({points[i], d[i], hit[i], move_of[i]});
  }
  // d0 from the start as the run snaps it (sim/episode_facts.h).
  const Vec3 start = sim.Snapped(ToVec3(episode["start_position"], "start_position"));
  t.start_distance_m = sim.GoalDistances({start}, goals)[0];
  t.called_stop = stopped;
  t.steps_taken = actions ? *actions : static_cast<int>(points.size()) - 1 + (stopped ? 1 : 0);
  t.reference = ReferenceOf(episode, reference);
  return MetricsDict(report::Score(t, o));
}

// DTW cost between two point sequences, with the metrics' code.
double DtwCost(const PointsArg& a, const PointsArg& b, const std::string& method) {
  const report::DtwMethod m = Take(report::ParseDtwMethod(method));
  const std::vector<Vec3> pa = ToVec3s(a, "path point"), pb = ToVec3s(b, "reference point");
  if (pa.empty() || pb.empty()) throw py::value_error("dtw needs two non-empty point sequences");
  py::gil_scoped_release free;
  return report::DtwBy(m, pa, pb);
}

}  // namespace

void BindMetrics(py::module_& m) {
  m.def("dtw", &DtwCost, py::arg("path"), py::arg("reference"), py::arg("method") = "fast",
        "The DTW cost (sum of 3-D Euclidean point distances along the warping path) of path "
        "against reference: method 'fast' (FastDTW radius 1, as the fastdtw package and "
        "VLN-CE's NDTW) or 'exact'.");
  m.def("score", &Score, py::arg("episode"), py::arg("path"), py::arg("stopped"),
        py::arg("protocol") = "vlnce", py::kw_only(), py::arg("simulator"),
        py::arg("success_distance_m") = 3.0, py::arg("dtw") = "fast", py::arg("moves") = py::none(),
        py::arg("actions") = py::none(), py::arg("collided") = py::none(),
        py::arg("reference") = "auto",
        "The episode's metrics with agnav rescore's code: `path` the dense positions from the "
        "start, `stopped` whether STOP was called, `simulator` the episode's scene (geodesic "
        "distances; d0 from the start snapped as a run snaps it), `moves` the move number of "
        "each point (default: each point its own), `collided` each point's collision flag "
        "(move_to's 'collided'; False for the start), `reference` what nDTW is measured "
        "against: 'gt' (the episode's gt locations), 'reference_path', or 'auto' (gt when "
        "there, else reference_path with a warning). NaN and inf stay floats.");
}

}  // namespace agnav::python
