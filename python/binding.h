// The inside of `import agnav` (the extension _agnav): one Bind<Area> per
// area of its Python API, which agnav_module.cc calls in order, and the types
// and conversions the areas share. Internal: nothing outside python/ includes
// it.
//
// What the binding owns: agnav's modules as Python sees them. It converts
// arguments as Python passes them (points, quaternions, observation dicts),
// turns a Status into an exception, holds the objects Python keeps (Dataset,
// PathFinder, Simulator) with their locks and the GIL, and lays out results
// as habitat-sim and R2R-CE do (tuples, dicts, numpy arrays).
// What it must not contain: navigation, rendering, tool or metric logic of its
// own. Each call converts, locks and calls the module that owns the work
// (store/, sim/, nav/, render/, agent/, report/), so Python gets the numbers of
// the harness, `agnav render`, `agnav nav` and `agnav rescore` (DESIGN.md).
// Nor anything of the agnav Python package (python/agnav/*.py builds on this).
//
// The areas, each in its own file: bind_dataset.cc (Dataset), bind_pathfinder.cc
// (PathFinder), bind_simulator.cc (Simulator: agent state, observations,
// actions, move_to), bind_tools.cc (query_depth, plan_move, map_image),
// bind_metrics.cc (dtw, score); bind_convert.cc holds the conversions below.
// Registration order is agnav_module.cc's: a class is registered before a
// signature that names it is defined (its docstring says the Python type).
//
// Frames and units, as habitat-sim: metres, +Y up; yaw in radians about +Y,
// positive to the left (counter-clockwise seen from above); forward is
// (-sin yaw, 0, -cos yaw). Views are agnav's rig: view k looks 360 k / N
// degrees to the left of the agent.
//
// Thread safety: a Simulator (and its PathFinder) may be called from several
// Python threads: its calls are serialised by a lock of its own (taken with
// the GIL released, so one thread rendering never blocks the interpreter).
// Rendering and path queries release the GIL, so a thread pool over several
// Simulators runs them in parallel.
#pragma once

// stl.h in every file of the module: a type's caster must be the same in all.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "agent/tools.h"
#include "base/geometry.h"
#include "base/status.h"
#include "nav/query.h"
#include "render/renderer.h"
#include "sim/scene_session.h"
#include "store/dataset.h"

namespace agnav::python {

namespace py = pybind11;

// The areas, in the order agnav_module.cc registers them.
void BindDataset(py::module_& m);     // Dataset
void BindPathFinder(py::module_& m);  // PathFinder
void BindSimulator(py::module_& m);   // Simulator (takes a Dataset, returns a PathFinder)
void BindTools(py::module_& m);       // map_image
void BindMetrics(py::module_& m);     // dtw, score (takes a Simulator)

// Errors carry agnav's Status message; the kind picks the Python exception.
[[noreturn]] void Raise(const Status& s);

template <typename T>
T Take(Result<T> r) {
  if (!r.ok()) Raise(r.status());
  return std::move(r).value();
}

// Arguments as Python passes them, named in signatures by what they take
// (pybind11 would say `handle`): the caster accepts any object and the
// conversion happens where the argument is used, so an error names it.
template <typename Tag>
struct Loose {
  py::object obj;
};
struct PointTag {
  static constexpr auto name = py::detail::const_name("Sequence[float]");
};
struct PointsTag {
  static constexpr auto name = py::detail::const_name("Sequence[Sequence[float]]");
};
struct QuaternionTag {
  static constexpr auto name = py::detail::const_name("Sequence[float]");
};
using PointArg = Loose<PointTag>;            // [x, y, z] in metres
using PointsArg = Loose<PointsTag>;          // a sequence of points
using QuaternionArg = Loose<QuaternionTag>;  // [x, y, z, w]

}  // namespace agnav::python

namespace pybind11::detail {
template <typename Tag>
struct type_caster<agnav::python::Loose<Tag>> {
  PYBIND11_TYPE_CASTER(agnav::python::Loose<Tag>, Tag::name);
  bool load(handle src, bool) {
    value.obj = reinterpret_borrow<object>(src);
    return true;
  }
  static handle cast(const agnav::python::Loose<Tag>& v, return_value_policy, handle) {
    return v.obj.inc_ref();
  }
};
}  // namespace pybind11::detail

namespace agnav::python {

// A point [x, y, z] of finite metres; `what` names the argument in the
// TypeError or ValueError otherwise.
Vec3 ToVec3(const py::handle& h, const char* what);
Vec3 ToVec3(const PointArg& p, const char* what);
// Every point of a sequence of points (each named `what`).
std::vector<Vec3> ToVec3s(const PointsArg& points, const char* what);
// Points as a list of (x, y, z) tuples.
py::list PointList(const std::vector<Vec3>& points);

// Holds a SceneState's lock; taken with the GIL released (a thread waiting
// for the lock must not hold the interpreter that the holder may need).
class SceneLock {
 public:
  explicit SceneLock(std::mutex& mu) {
    py::gil_scoped_release free;
    lock_ = std::unique_lock<std::mutex>(mu);
  }

 private:
  std::unique_lock<std::mutex> lock_;
};

// Releases the GIL, then holds a SceneState's lock; undone in reverse (the
// lock dropped before the GIL is taken back). For calls that run no Python
// while locked: the GIL is given up once, not taken back between the lock
// and the work, so a thread holding the lock never waits for the interpreter.
class GilFreeLock {
 public:
  explicit GilFreeLock(std::mutex& mu) : free_(), lock_(mu) {}

 private:
  py::gil_scoped_release free_;  // first: constructed before, destroyed after the lock
  std::lock_guard<std::mutex> lock_;
};

// --- Dataset (bind_dataset.cc) -----------------------------------------------

class Dataset {
 public:
  explicit Dataset(const std::string& path);
  std::vector<std::string> Scenes();
  std::vector<std::string> Splits();
  py::list Episodes(const std::string& split);
  std::string Path() const;
  store::Dataset* get() { return dataset_.get(); }

 private:
  std::shared_ptr<store::Dataset> dataset_;
};

// --- PathFinder (bind_pathfinder.cc) ------------------------------------------

// The loaded scene and everything over it; shared by the Simulator and its
// PathFinder (which stays valid as long as either lives).
struct SceneState {
  std::unique_ptr<sim::SceneSession> session;
  std::unique_ptr<nav::NavQuery> query;
  std::unique_ptr<render::Renderer> renderer;
  render::Rig rig;
  render::RenderOptions render_options;
  agent::ToolConfig tools;
  Pose pose;
  // Serialises every call that reads or moves the query, the renderer or
  // the pose (NavQuery and Renderer are one-thread objects).
  std::mutex mu;
  uint64_t rng = 0;  // get_random_navigable_point's stream (PathFinder.seed)
};

class PathFinder {
 public:
  explicit PathFinder(std::shared_ptr<SceneState> s) : s_(std::move(s)) {}
  double GeodesicDistance(const PointArg& a, const PointArg& b);
  py::list FindPath(const PointArg& a, const PointArg& b);
  py::tuple SnapPoint(const PointArg& p);
  bool IsNavigable(const PointArg& p, double max_y_delta);
  double IslandRadius(const PointArg& p);
  double DistanceToClosestObstacle(const PointArg& p, double max_search_radius);
  int Island(const PointArg& p);

  // --- habitat-sim's PathFinder (agnav.habitat wraps these) ---------------

  // The multi-goal shortest path: (geodesic distance, its points); (inf, [])
  // when there is none.
  py::tuple FindPathTo(const PointArg& start, const PointsArg& ends);
  py::tuple TryStep(const PointArg& start, const PointArg& end, bool sliding);
  py::tuple SnapPointOnIsland(const PointArg& p, int island);
  // A uniform point of the navmesh (island >= 0: of that island), drawn from
  // the stream seed() set; NaNs when none can be drawn.
  py::tuple RandomNavigablePoint(int max_tries, int island);
  void Seed(uint64_t seed);
  py::tuple ClosestObstacle(const PointArg& p, double max_search_radius);
  int NumIslands() const;
  double IslandArea(int island) const;
  py::tuple Bounds() const;
  // habitat-sim's get_topdown_view: is_navigable(x, height, z, 0.5) on a
  // grid over the bounds, rows along z, columns along x, both stepped in float.
  py::array TopDownView(float meters_per_pixel, float height);

 private:
  // The shortest path from `from` to the nearest goal, under the lock with
  // the GIL released.
  nav::GeodesicPath Path(const Vec3& from, const std::vector<Vec3>& goals);
  // fn(query, point) for a point given from Python, under the lock.
  template <typename Fn>
  std::invoke_result_t<Fn, const nav::NavQuery&, const Vec3&> AtPoint(const PointArg& p, Fn fn);
  std::shared_ptr<SceneState> s_;
};

// --- Simulator (bind_simulator.cc; its tools in bind_tools.cc) ----------------

class Simulator {
 public:
  Simulator(Dataset& dataset, const std::string& scene_id, int views, int width, int height,
            double hfov_deg, double camera_height_m, bool headlight, double max_depth_m,
            int threads);

  PathFinder pathfinder() { return PathFinder(s_); }

  void SetAgentState(const PointArg& position, std::optional<double> yaw,
                     std::optional<QuaternionArg> rotation);
  py::tuple GetAgentState() const;
  py::dict GetObservations();
  // One view of its own size, field of view and height from the same loaded
  // scene (agnav.vlnce's sensors, which differ from the rig and from each
  // other): at the agent's pose, turned by yaw_offset (radians, left
  // positive) and moved by (right_m, back_m) in the agent's frame (habitat's
  // sensor POSITION x and z).
  py::dict GetView(int width, int height, double hfov_deg, double camera_height_m,
                   double yaw_offset, double right_m, double back_m);
  // One forward step of `amount_m` metres through the step filter (habitat's
  // move_forward of that actuation amount); returns whether it collided.
  bool StepForward(double amount_m);
  bool Step(const std::string& action);
  py::dict MoveTo(double theta, double rho);

  // The tools over an observation dict (bind_tools.cc).
  py::dict QueryDepth(const py::dict& obs_dict, int view, double u, double v);
  py::dict PlanMove(const py::dict& obs_dict, int view, double u, double v);

  // C++ rendering of the rig (or, with width > 0, of that one view) `n`
  // times at the current pose, for the Python/C++ benchmark; returns seconds.
  double RenderSeconds(int n, int width, int height, double hfov_deg, double camera_height_m);

  // Geodesic distance of every point to the episode's goals (+inf when
  // unreachable): what the metrics need.
  std::vector<double> GoalDistances(const std::vector<Vec3>& points,
                                    const std::vector<Vec3>& goals);
  // `p` snapped onto the navmesh (itself when nothing is near).
  Vec3 Snapped(const Vec3& p);

  const render::Rig& rig() const { return s_->rig; }
  agent::ToolConfig& tools() { return s_->tools; }
  std::string scene_id() const { return s_->session->scene_id(); }

 private:
  void CheckPixel(int view, double u, double v) const;  // bind_tools.cc
  py::dict RenderDict(const render::Rig& rig);
  static render::Rig OneView(int width, int height, double hfov_deg, double camera_height_m);
  std::shared_ptr<SceneState> s_;
};

}  // namespace agnav::python
