// `import agnav`: the dataset, one scene's simulator (pathfinder, agent
// state, RGB-D observations, Habitat's discrete actions, move_to), the
// AgenticNav tools over an observation and the metrics, from Python, with
// agnav's own code (DESIGN.md: the harness, `agnav render`, `agnav nav` and
// `agnav rescore` call the same functions).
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
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "agent/images.h"
#include "agent/tools.h"
#include "base/status.h"
#include "nav/motion.h"
#include "render/renderer.h"
#include "report/dtw.h"
#include "report/metrics.h"
#include "sim/scene_session.h"
#include "store/dataset.h"

namespace py = pybind11;

namespace agnav::python {
namespace {

// Errors carry agnav's Status message; the kind picks the Python exception.
[[noreturn]] void Raise(const Status& s) {
  switch (s.code()) {
    case Status::Code::kNotFound:
      throw py::key_error(s.message());
    case Status::Code::kInvalidArgument:
      throw py::value_error(s.message());
    default:
      throw std::runtime_error(s.message());
  }
}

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

}  // namespace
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
namespace {

Vec3 ToVec3(const py::handle& h, const char* what) {
  std::vector<double> v;
  try {
    v = h.cast<std::vector<double>>();
  } catch (const py::cast_error&) {
    throw py::type_error(std::string(what) + " must be 3 numbers [x, y, z] (metres)");
  }
  if (v.size() != 3) throw py::value_error(std::string(what) + " must be 3 numbers [x, y, z]");
  for (double x : v) {
    if (!std::isfinite(x)) throw py::value_error(std::string(what) + " must be finite");
  }
  return {v[0], v[1], v[2]};
}

Vec3 ToVec3(const PointArg& p, const char* what) { return ToVec3(p.obj, what); }

std::vector<Vec3> ToVec3s(const PointsArg& points, const char* what) {
  if (!py::isinstance<py::iterable>(points.obj) || py::isinstance<py::str>(points.obj)) {
    throw py::type_error(std::string(what) + "s must be a sequence of [x, y, z] points");
  }
  std::vector<Vec3> out;
  for (const py::handle& p : points.obj) out.push_back(ToVec3(p, what));
  return out;
}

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

py::list PointList(const std::vector<Vec3>& points) {
  py::list out;
  for (const Vec3& p : points) out.append(py::make_tuple(p[0], p[1], p[2]));
  return out;
}

// --- Dataset ----------------------------------------------------------------

py::dict EpisodeDict(const store::Episode& e) {
  py::dict d;
  d["episode_id"] = e.episode_id;
  d["trajectory_id"] = e.trajectory_id;
  d["scene_id"] = e.scene_id;
  d["scene_path"] = e.scene_path;
  d["start_position"] = std::vector<double>(e.start_position.begin(), e.start_position.end());
  d["start_rotation"] = std::vector<double>(e.start_rotation.begin(), e.start_rotation.end());
  py::list goals;
  for (const auto& g : e.goals) {
    py::dict gd;
    gd["position"] = std::vector<double>(g.position.begin(), g.position.end());
    gd["radius"] = g.radius;
    goals.append(gd);
  }
  d["goals"] = goals;
  py::dict instruction;
  instruction["instruction_text"] = e.instruction_text;
  instruction["instruction_tokens"] = e.instruction_tokens;
  d["instruction"] = instruction;
  py::list reference;
  for (const auto& p : e.reference_path) reference.append(std::vector<double>(p.begin(), p.end()));
  d["reference_path"] = reference;
  py::dict info;
  info["geodesic_distance"] = e.geodesic_distance ? py::cast(*e.geodesic_distance) : py::none();
  d["info"] = info;
  if (e.has_gt) {
    py::list locations;
    for (const auto& p : e.gt_locations) locations.append(std::vector<double>(p.begin(), p.end()));
    py::dict gt;
    gt["locations"] = locations;
    gt["actions"] = e.gt_actions;
    d["gt"] = gt;
  }
  return d;
}

class Dataset {
 public:
  explicit Dataset(const std::string& path)
      : dataset_(Take(store::Dataset::Open(path, /*create=*/false))) {}
  std::vector<std::string> Scenes() {
    std::vector<std::string> ids;
    for (const auto& s : Take(dataset_->ListScenes())) ids.push_back(s.scene_id);
    return ids;
  }
  std::vector<std::string> Splits() { return Take(dataset_->ListSplits()); }
  py::list Episodes(const std::string& split) {
    py::list out;
    for (const auto& e : Take(dataset_->LoadEpisodes(split))) out.append(EpisodeDict(e));
    return out;
  }
  std::string Path() const { return dataset_->dir(); }
  store::Dataset* get() { return dataset_.get(); }

 private:
  std::shared_ptr<store::Dataset> dataset_;
};

// --- Simulator --------------------------------------------------------------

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
  double GeodesicDistance(const PointArg& a, const PointArg& b) {
    nav::GeodesicPath p = Path(ToVec3(a, "a"), {ToVec3(b, "b")});
    return p.reachable ? p.distance_m : std::numeric_limits<double>::infinity();
  }
  py::list FindPath(const PointArg& a, const PointArg& b) {
    nav::GeodesicPath p = Path(ToVec3(a, "a"), {ToVec3(b, "b")});
    return p.reachable ? PointList(p.points) : py::list();
  }
  py::tuple SnapPoint(const PointArg& p) { return SnapPointOnIsland(p, -1); }
  bool IsNavigable(const PointArg& p, double max_y_delta) {
    return AtPoint(
        p, [&](const nav::NavQuery& q, const Vec3& x) { return q.IsNavigable(x, max_y_delta); });
  }
  double IslandRadius(const PointArg& p) {
    return AtPoint(p, [](const nav::NavQuery& q, const Vec3& x) { return q.IslandRadius(x); });
  }
  double DistanceToClosestObstacle(const PointArg& p, double max_search_radius) {
    return AtPoint(p, [&](const nav::NavQuery& q, const Vec3& x) {
      return q.DistanceToClosestObstacle(x, max_search_radius);
    });
  }
  int Island(const PointArg& p) {
    return AtPoint(p, [](const nav::NavQuery& q, const Vec3& x) { return q.IslandAt(x); });
  }

  // --- habitat-sim's PathFinder (agnav.habitat wraps these) ---------------

  // The multi-goal shortest path: (geodesic distance, its points); (inf, [])
  // when there is none.
  py::tuple FindPathTo(const PointArg& start, const PointsArg& ends) {
    const Vec3 from = ToVec3(start, "requested_start");
    nav::GeodesicPath p = Path(from, ToVec3s(ends, "requested end"));
    if (!p.reachable) return py::make_tuple(std::numeric_limits<double>::infinity(), py::list());
    return py::make_tuple(p.distance_m, PointList(p.points));
  }
  py::tuple TryStep(const PointArg& start, const PointArg& end, bool sliding) {
    const Vec3 from = ToVec3(start, "start"), to = ToVec3(end, "end");
    SceneLock lock(s_->mu);
    const Vec3 r = s_->query->TryStep(from, to, sliding).position;
    return py::make_tuple(r[0], r[1], r[2]);
  }
  py::tuple SnapPointOnIsland(const PointArg& p, int island) {
    const nav::Snap s = AtPoint(
        p, [&](const nav::NavQuery& q, const Vec3& x) { return q.SnapPointOnIsland(x, island); });
    if (!s.found) {
      const double nan = std::numeric_limits<double>::quiet_NaN();
      return py::make_tuple(nan, nan, nan);
    }
    return py::make_tuple(s.point[0], s.point[1], s.point[2]);
  }
  // A uniform point of the navmesh (island >= 0: of that island), drawn from
  // the stream seed() set; NaNs when none can be drawn.
  py::tuple RandomNavigablePoint(int max_tries, int island) {
    SceneLock lock(s_->mu);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (int i = 0; i < std::max(1, max_tries); ++i) {
      Result<Vec3> p = s_->query->RandomPoint(&s_->rng, island);
      if (p.ok()) return py::make_tuple((*p)[0], (*p)[1], (*p)[2]);
      if (p.status().code() == Status::Code::kNotFound) break;
    }
    return py::make_tuple(nan, nan, nan);
  }
  void Seed(uint64_t seed) {
    SceneLock lock(s_->mu);
    s_->rng = seed;
  }
  py::tuple ClosestObstacle(const PointArg& p, double max_search_radius) {
    const nav::ObstacleHit h = AtPoint(p, [&](const nav::NavQuery& q, const Vec3& x) {
      return q.ClosestObstacle(x, max_search_radius);
    });
    return py::make_tuple(py::make_tuple(h.position[0], h.position[1], h.position[2]),
                          py::make_tuple(h.normal[0], h.normal[1], h.normal[2]), h.distance_m);
  }
  int NumIslands() const { return s_->query->mesh().island_count(); }
  double IslandArea(int island) const {
    const nav::NavMesh& m = s_->query->mesh();
    if (island < 0) return m.NavigableArea();
    if (island >= m.island_count()) {
      throw py::value_error("island_index " + std::to_string(island) + " is not one of the " +
                            std::to_string(m.island_count()) + " islands");
    }
    return m.IslandSurfaceArea(island);
  }
  py::tuple Bounds() const {
    const auto lo = s_->query->mesh().bounds_min(), hi = s_->query->mesh().bounds_max();
    return py::make_tuple(py::make_tuple(lo[0], lo[1], lo[2]), py::make_tuple(hi[0], hi[1], hi[2]));
  }
  // habitat-sim's get_topdown_view: is_navigable(x, height, z, 0.5) on a
  // grid over the bounds, rows along z, columns along x, both stepped in float.
  py::array TopDownView(float meters_per_pixel, float height) {
    if (!(meters_per_pixel > 0)) throw py::value_error("meters_per_pixel must be > 0");
    const auto lo = s_->query->mesh().bounds_min(), hi = s_->query->mesh().bounds_max();
    const int cols = static_cast<int>(std::abs(lo[0] - hi[0]) / meters_per_pixel);
    const int rows = static_cast<int>(std::abs(lo[2] - hi[2]) / meters_per_pixel);
    if (double(rows) * cols > 1e8) throw py::value_error("the top-down view would be too large");
    std::vector<bool> cells(size_t(rows) * cols);
    {
      GilFreeLock lock(s_->mu);
      float z = std::min(lo[2], hi[2]);
      for (int r = 0; r < rows; ++r, z += meters_per_pixel) {
        float x = std::min(lo[0], hi[0]);
        for (int c = 0; c < cols; ++c, x += meters_per_pixel) {
          cells[size_t(r) * cols + c] = s_->query->IsNavigable({x, height, z}, 0.5);
        }
      }
    }
    py::array_t<bool> out({rows, cols});
    auto view = out.mutable_unchecked<2>();
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) view(r, c) = cells[size_t(r) * cols + c];
    }
    return out;
  }

 private:
  // The shortest path from `from` to the nearest goal, under the lock with
  // the GIL released.
  nav::GeodesicPath Path(const Vec3& from, const std::vector<Vec3>& goals) {
    GilFreeLock lock(s_->mu);
    return s_->query->Geodesic(from, goals);
  }
  // fn(query, point) for a point given from Python, under the lock.
  template <typename Fn>
  std::invoke_result_t<Fn, const nav::NavQuery&, const Vec3&> AtPoint(const PointArg& p, Fn fn) {
    const Vec3 point = ToVec3(p, "point");
    SceneLock lock(s_->mu);
    return fn(*s_->query, point);
  }
  std::shared_ptr<SceneState> s_;
};

// A view's arrays, handed to numpy without a copy: the vectors move into
// capsules that numpy frees with the array.
template <typename T>
py::array Owned(std::vector<T>&& data, std::vector<py::ssize_t> shape) {
  auto* held = new std::vector<T>(std::move(data));
  py::capsule owner(held, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(shape, held->data(), owner);
}

py::dict ObservationDict(render::Observation&& obs) {
  py::dict d;
  for (size_t k = 0; k < obs.views.size(); ++k) {
    render::View& v = obs.views[k];
    const py::ssize_t h = v.height, w = v.width;
    d[("rgb_" + std::to_string(k)).c_str()] = Owned(std::move(v.rgb), {h, w, 3});
    d[("depth_" + std::to_string(k)).c_str()] = Owned(std::move(v.depth), {h, w});
  }
  return d;
}

// An array's dtype, or another object's type name, for messages.
std::string KindOf(const py::handle& h) {
  if (py::hasattr(h, "dtype")) return py::str(h.attr("dtype")).cast<std::string>();
  return py::str(py::type::of(h).attr("__name__")).cast<std::string>();
}

// The C++ observation of an observation dict (a copy: the tools read it).
render::Observation ObservationOf(const py::dict& d, const render::Rig& rig) {
  render::Observation obs;
  obs.views.resize(rig.views);
  const int W = rig.camera.width, H = rig.camera.height;
  for (int k = 0; k < rig.views; ++k) {
    const std::string rgb_key = "rgb_" + std::to_string(k),
                      depth_key = "depth_" + std::to_string(k);
    if (!d.contains(rgb_key) || !d.contains(depth_key)) {
      throw py::key_error("the observation has no " + rgb_key + "/" + depth_key +
                          " (pass what get_observations() returned)");
    }
    // No casts: uint16 millimetres read as float metres would be 1000 times too far.
    const py::handle rgb_in = d[rgb_key.c_str()], depth_in = d[depth_key.c_str()];
    if (!py::isinstance<py::array_t<uint8_t>>(rgb_in) ||
        !py::isinstance<py::array_t<float>>(depth_in)) {
      throw py::type_error(
          "view " + std::to_string(k) + ": " + rgb_key + " must be a uint8 array and " + depth_key +
          " a float32 array of metres (got " + KindOf(rgb_in) + " and " + KindOf(depth_in) + ")");
    }
    auto rgb = py::array_t<uint8_t, py::array::c_style>::ensure(rgb_in);
    auto depth = py::array_t<float, py::array::c_style>::ensure(depth_in);
    if (!rgb || !depth || rgb.ndim() != 3 || rgb.shape(0) != H || rgb.shape(1) != W ||
        rgb.shape(2) != 3 || depth.ndim() != 2 || depth.shape(0) != H || depth.shape(1) != W) {
      throw py::value_error("view " + std::to_string(k) + " must be " + std::to_string(H) + "x" +
                            std::to_string(W) + "x3 uint8 RGB and " + std::to_string(H) + "x" +
                            std::to_string(W) + " float32 depth, as the simulator's rig");
    }
    render::View& v = obs.views[k];
    v.width = W;
    v.height = H;
    v.yaw_offset = rig.ViewYaw(k);
    v.rgb.assign(rgb.data(), rgb.data() + rgb.size());
    v.depth.assign(depth.data(), depth.data() + depth.size());
  }
  return obs;
}

py::dict PlanDict(const agent::MovePlan& p) {
  py::dict d;
  d["execute"] = p.execute();
  d["theta"] = p.theta;
  d["theta_deg"] = p.theta * 180 / M_PI;
  d["rho"] = p.rho;
  d["reason"] = p.execute() ? py::none() : py::cast(std::string(agent::ReselectName(p.reselect)));
  d["target_distance_m"] = p.target_distance_m;
  return d;
}

class Simulator {
 public:
  Simulator(Dataset& dataset, const std::string& scene_id, int views, int width, int height,
            double hfov_deg, double camera_height_m, bool headlight, double max_depth_m,
            int threads)
      : s_(std::make_shared<SceneState>()) {
    s_->rig.views = views;
    s_->rig.camera.width = width;
    s_->rig.camera.height = height;
    s_->rig.camera.hfov_deg = hfov_deg;
    s_->rig.camera_height_m = camera_height_m;
    if (Status st = s_->rig.Validate(); !st.ok()) Raise(st);
    s_->render_options.headlight = headlight;
    s_->render_options.max_depth_m = max_depth_m;
    s_->render_options.threads = threads;
    if (Status st = s_->render_options.Validate(); !st.ok()) Raise(st);
    s_->session = Take(sim::SceneSession::Open(dataset.get(), scene_id));
    s_->query = Take(s_->session->NewQuery());
    s_->renderer =
        std::make_unique<render::Renderer>(s_->session->render_scene(), s_->render_options);
  }

  PathFinder pathfinder() { return PathFinder(s_); }

  void SetAgentState(const PointArg& position, std::optional<double> yaw,
                     std::optional<QuaternionArg> rotation) {
    Pose pose;
    pose.position = ToVec3(position, "position");
    if (rotation && yaw) throw py::value_error("give yaw or rotation, not both");
    if (rotation) {
      std::vector<double> q;
      try {
        q = rotation->obj.cast<std::vector<double>>();
      } catch (const py::cast_error&) {
        throw py::type_error("rotation must be a quaternion [x, y, z, w] of 4 numbers");
      }
      if (q.size() != 4) throw py::value_error("rotation must be a quaternion [x, y, z, w]");
      const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      // Episode files store unit quaternions to ~1e-7; anything else is not a rotation.
      if (!std::isfinite(norm) || std::abs(norm - 1) > 1e-3) {
        throw py::value_error("rotation [x, y, z, w] must be a unit quaternion (its norm is " +
                              std::to_string(norm) + ")");
      }
      pose.yaw = nav::YawFromQuaternion({q[0], q[1], q[2], q[3]});
    } else if (yaw) {
      const double y = *yaw;
      if (!std::isfinite(y)) throw py::value_error("yaw must be a finite number of radians");
      pose.yaw = nav::WrapAngle(y);
    } else {
      throw py::value_error("give yaw (radians) or rotation [x, y, z, w]");
    }
    SceneLock lock(s_->mu);
    s_->pose = pose;
  }

  py::tuple GetAgentState() const {
    SceneLock lock(s_->mu);
    return py::make_tuple(
        py::make_tuple(s_->pose.position[0], s_->pose.position[1], s_->pose.position[2]),
        s_->pose.yaw);
  }

  py::dict GetObservations() { return RenderDict(s_->rig); }

  // One view of its own size, field of view and height from the same loaded
  // scene (agnav.vlnce's sensors, which differ from the rig and from each
  // other): at the agent's pose, turned by yaw_offset (radians, left
  // positive) and moved by (right_m, back_m) in the agent's frame (habitat's
  // sensor POSITION x and z).
  py::dict GetView(int width, int height, double hfov_deg, double camera_height_m,
                   double yaw_offset, double right_m, double back_m) {
    if (!std::isfinite(yaw_offset) || !std::isfinite(right_m) || !std::isfinite(back_m)) {
      throw py::value_error("yaw_offset, right_m and back_m must be finite");
    }
    const render::Rig rig = OneView(width, height, hfov_deg, camera_height_m);
    render::Observation obs;
    {
      GilFreeLock lock(s_->mu);
      Pose at = s_->pose;
      at.position += YawRotation(at.yaw) * Vec3(right_m, 0, back_m);
      at.yaw = nav::WrapAngle(at.yaw + yaw_offset);
      obs = s_->renderer->Render(rig, at);
    }
    return ObservationDict(std::move(obs));
  }

  // One forward step of `amount_m` metres through the step filter (habitat's
  // move_forward of that actuation amount); returns whether it collided.
  bool StepForward(double amount_m) {
    if (!std::isfinite(amount_m) || amount_m < 0 || amount_m > 100) {
      throw py::value_error("a forward step must be in [0, 100] metres");
    }
    SceneLock lock(s_->mu);
    const Vec3 to = s_->pose.position + amount_m * Forward(s_->pose.yaw);
    const nav::StepResult r = s_->query->TryStep(s_->pose.position, to);
    s_->pose.position = r.position;
    return r.collided;
  }

  bool Step(const std::string& action) {
    nav::Action a;
    if (action == "move_forward") {
      a = nav::Action::kForward;
    } else if (action == "turn_left") {
      a = nav::Action::kLeft;
    } else if (action == "turn_right") {
      a = nav::Action::kRight;
    } else if (action == "stop") {
      return false;
    } else {
      throw py::value_error("action must be move_forward, turn_left, turn_right or stop, not '" +
                            action + "'");
    }
    SceneLock lock(s_->mu);
    std::optional<nav::SubStep> s = nav::Apply(*s_->query, a, &s_->pose);
    return s && s->collided;
  }

  py::dict MoveTo(double theta, double rho) {
    if (!std::isfinite(theta) || !std::isfinite(rho) || rho < 0) {
      throw py::value_error("theta (radians) must be finite and rho (metres) >= 0");
    }
    std::vector<nav::SubStep> steps;
    {
      GilFreeLock lock(s_->mu);
      steps = nav::ExecuteMove(*s_->query, theta, rho, &s_->pose);
    }
    std::vector<Vec3> path;
    py::list collided;
    int collisions = 0;
    for (const auto& s : steps) {
      path.push_back(s.position);
      collided.append(s.collided);
      collisions += s.collided;
    }
    py::dict d;
    d["path"] = PointList(path);
    d["collided"] = collided;
    d["collisions"] = collisions;
    d["actions"] = static_cast<int>(std::lround(std::abs(theta) * 180 / M_PI / nav::kTurnDeg)) +
                   static_cast<int>(steps.size());
    return d;
  }

  py::dict QueryDepth(const py::dict& obs_dict, int view, double u, double v) {
    const render::Observation obs = ObservationOf(obs_dict, s_->rig);
    CheckPixel(view, u, v);
    agent::DepthSample s;
    {
      py::gil_scoped_release free;
      s = agent::QueryDepth(obs, s_->rig, view, u, v, s_->tools);
    }
    py::dict d;
    d["depth_m"] = s.depth_m;
    d["min_m"] = s.min_m;
    d["mean_m"] = s.mean_m;
    d["median_m"] = s.median_m;
    d["valid"] = s.valid;
    d["clipped"] = s.depth_m >= s_->render_options.max_depth_m - 1e-4;
    d["preview"] = PlanDict(s.preview);
    return d;
  }

  py::dict PlanMove(const py::dict& obs_dict, int view, double u, double v) {
    const render::Observation obs = ObservationOf(obs_dict, s_->rig);
    CheckPixel(view, u, v);
    agent::MovePlan p;
    {
      py::gil_scoped_release free;
      p = agent::PlanMove(obs, s_->rig, view, u, v, s_->tools);
    }
    return PlanDict(p);
  }

  // C++ rendering of the rig (or, with width > 0, of that one view) `n`
  // times at the current pose, for the Python/C++ benchmark; returns seconds.
  double RenderSeconds(int n, int width, int height, double hfov_deg, double camera_height_m) {
    const render::Rig rig = width > 0 ? OneView(width, height, hfov_deg, camera_height_m) : s_->rig;
    GilFreeLock lock(s_->mu);
    render::Observation obs;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) s_->renderer->RenderInto(rig, s_->pose, &obs);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  // Geodesic distance of every point to the episode's goals (+inf when
  // unreachable): what the metrics need.
  std::vector<double> GoalDistances(const std::vector<Vec3>& points,
                                    const std::vector<Vec3>& goals) {
    GilFreeLock lock(s_->mu);
    std::vector<double> out;
    for (const Vec3& p : points) {
      nav::GeodesicPath g = s_->query->Geodesic(p, goals);
      out.push_back(g.reachable ? g.distance_m : std::numeric_limits<double>::infinity());
    }
    return out;
  }

  // `p` snapped onto the navmesh (itself when nothing is near).
  Vec3 Snapped(const Vec3& p) {
    SceneLock lock(s_->mu);
    const nav::Snap s = s_->query->SnapPoint(p);
    return s.found ? s.point : p;
  }

  const render::Rig& rig() const { return s_->rig; }
  agent::ToolConfig& tools() { return s_->tools; }
  std::string scene_id() const { return s_->session->scene_id(); }

 private:
  void CheckPixel(int view, double u, double v) const {
    if (view < 0 || view >= s_->rig.views || !(u >= 0 && u <= 1) || !(v >= 0 && v <= 1)) {
      throw py::value_error("view must be in [0, " + std::to_string(s_->rig.views - 1) +
                            "] and u, v in [0, 1]");
    }
  }
  py::dict RenderDict(const render::Rig& rig) {
    render::Observation obs;
    {
      GilFreeLock lock(s_->mu);
      obs = s_->renderer->Render(rig, s_->pose);
    }
    return ObservationDict(std::move(obs));
  }
  static render::Rig OneView(int width, int height, double hfov_deg, double camera_height_m) {
    render::Rig rig;
    rig.views = 1;
    rig.camera.width = width;
    rig.camera.height = height;
    rig.camera.hfov_deg = hfov_deg;
    rig.camera_height_m = camera_height_m;
    if (Status st = rig.Validate(); !st.ok()) Raise(st);
    return rig;
  }
  std::shared_ptr<SceneState> s_;
};

// --- Tools without a simulator, metrics ------------------------------------

py::bytes MapImage(const PointsArg& nodes, const PointsArg& path, const PointArg& position,
                   double yaw, int size_px) {
  agent::MapInput in;
  in.nodes = ToVec3s(nodes, "node");
  in.path = ToVec3s(path, "path point");
  in.pose = {ToVec3(position, "position"), yaw};
  agent::MapImageOptions o;
  o.size_px = size_px;
  return py::bytes(Take(agent::DrawMapImage(in, o)));
}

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
}  // namespace agnav::python

PYBIND11_MODULE(_agnav, m) {
  using namespace agnav::python;
  m.doc() =
      "agnav: the VLN-CE simulator, pathfinder, AgenticNav tools and metrics on the CPU.\n"
      "Frames as habitat-sim: metres, +Y up, yaw in radians about +Y, positive to the left.";
  py::class_<Dataset>(m, "Dataset", "An ingested agnav dataset (dataset.sqlite + scenes/).")
      .def(py::init<const std::string&>(), py::arg("path"),
           "Opens the dataset that `agnav ingest` wrote at path (read only).")
      .def("scenes", &Dataset::Scenes, "The ids of the ingested scenes.")
      .def("splits", &Dataset::Splits, "The episode splits.")
      .def("episodes", &Dataset::Episodes, py::arg("split"),
           "The episodes of `split` as dicts in the R2R-CE layout (episode_id, scene_id, "
           "start_position, start_rotation [x, y, z, w], goals [{position, radius}], "
           "instruction {instruction_text, instruction_tokens}, reference_path, info), with "
           "`gt` {locations, actions} when ground truth was ingested. Positions in metres.")
      .def_property_readonly("path", &Dataset::Path, "The dataset's folder.");
  py::class_<PathFinder>(m, "PathFinder", "The scene's navmesh, as habitat_sim.PathFinder.")
      .def("geodesic_distance", &PathFinder::GeodesicDistance, py::arg("a"), py::arg("b"),
           "Shortest walkable distance from a to b in metres; inf across islands.")
      .def("find_path", &PathFinder::FindPath, py::arg("a"), py::arg("b"),
           "The shortest path's corner points from a to b ([] when unreachable).")
      .def("snap_point", &PathFinder::SnapPoint, py::arg("point"),
           "The nearest navmesh point (NaNs when none is within Habitat's search box).")
      .def("is_navigable", &PathFinder::IsNavigable, py::arg("point"), py::arg("max_y_delta") = 0.5,
           "Whether the point is on the navmesh, as habitat-sim says it: within 1 cm of it "
           "across and max_y_delta metres of its floor.")
      .def("island_radius", &PathFinder::IslandRadius, py::arg("point"),
           "The radius (m) of the point's island, as habitat-sim's; 0 off the navmesh.")
      .def("distance_to_closest_obstacle", &PathFinder::DistanceToClosestObstacle, py::arg("point"),
           py::arg("max_search_radius") = 2.0,
           "Metres from the point's snapped position to the navmesh boundary, searched within "
           "max_search_radius (returned when none is nearer); inf off the navmesh.")
      .def("island", &PathFinder::Island, py::arg("point"),
           "The island (connected component) of the point; -1 off the navmesh.")
      .def("_find_path", &PathFinder::FindPathTo, py::arg("requested_start"),
           py::arg("requested_ends"),
           "(geodesic distance, points) to the nearest end; (inf, []) when none is reachable.")
      .def("_try_step", &PathFinder::TryStep, py::arg("start"), py::arg("end"), py::arg("sliding"),
           "habitat-sim's tryStep (sliding) or tryStep without sliding: where the step ends.")
      .def("_snap_point", &PathFinder::SnapPointOnIsland, py::arg("point"), py::arg("island_index"),
           "The nearest navmesh point of that island (-1: any); NaNs when none is in the box.")
      .def("_random_navigable_point", &PathFinder::RandomNavigablePoint, py::arg("max_tries"),
           py::arg("island_index"),
           "A uniform navmesh point (of the island when >= 0) from seed()'s stream; NaNs if none.")
      .def("_seed", &PathFinder::Seed, py::arg("seed"),
           "Seeds the stream of _random_navigable_point.")
      .def("_closest_obstacle", &PathFinder::ClosestObstacle, py::arg("point"),
           py::arg("max_search_radius"),
           "((x, y, z) of the nearest boundary point, its normal, distance); distance = "
           "max_search_radius when none is nearer.")
      .def("_num_islands", &PathFinder::NumIslands, "The navmesh's islands.")
      .def("_island_area", &PathFinder::IslandArea, py::arg("island_index"),
           "The island's walkable area in m^2 (-1: the whole navmesh's).")
      .def("_bounds", &PathFinder::Bounds, "((min x, y, z), (max x, y, z)) of the navmesh.")
      .def("_topdown_view", &PathFinder::TopDownView, py::arg("meters_per_pixel"),
           py::arg("height"),
           "habitat-sim's get_topdown_view: a bool grid, rows along z, columns along x.");
  py::class_<Simulator>(m, "Simulator",
                        "One loaded scene with agnav's rig: views at 360 k / N degrees to the "
                        "left, a pinhole camera of hfov_deg at camera_height_m above the base.")
      .def(py::init<Dataset&, const std::string&, int, int, int, double, double, bool, double,
                    int>(),
           py::arg("dataset"), py::arg("scene_id"), py::arg("views") = 4, py::arg("width") = 512,
           py::arg("height") = 512, py::arg("hfov_deg") = 90.0, py::arg("camera_height_m") = 1.25,
           py::arg("headlight") = false, py::arg("max_depth_m") = 10.0, py::arg("threads") = 0,
           py::keep_alive<1, 2>(),
           "threads: render threads of this simulator (0: one per core; 1 for a Python thread "
           "pool of simulators)")
      .def_property_readonly("pathfinder", &Simulator::pathfinder,
                             "agnav's PathFinder over the scene's navmesh.")
      .def_property_readonly("scene_id", &Simulator::scene_id, "The loaded scene's id.")
      .def("set_agent_state", &Simulator::SetAgentState, py::arg("position"),
           py::arg("yaw") = py::none(), py::arg("rotation") = py::none(),
           "Places the agent: position in metres (its base), yaw in radians about +Y "
           "(positive left), or rotation as a quaternion [x, y, z, w]. Not snapped.")
      .def("get_agent_state", &Simulator::GetAgentState, "((x, y, z), yaw in radians)")
      .def("get_observations", &Simulator::GetObservations,
           "{'rgb_k': HxWx3 uint8, 'depth_k': HxW float32 metres (0: no surface; clipped "
           "to max_depth_m)} for each view k, rendered at the agent's pose.")
      .def("step", &Simulator::Step, py::arg("action"),
           "Habitat's discrete action: move_forward (0.25 m, sliding), turn_left or "
           "turn_right (15 degrees); returns whether the move collided.")
      .def("move_to", &Simulator::MoveTo, py::arg("theta"), py::arg("rho"),
           "move_to as the harness executes it: turn by theta (radians, left positive) in 15 "
           "degree actions, then floor(rho / 0.25) forward steps. Returns {path, collided, "
           "collisions, actions}.")
      .def("query_depth", &Simulator::QueryDepth, py::arg("obs"), py::arg("view"), py::arg("u"),
           py::arg("v"),
           "The query_depth tool at (u, v) in [0, 1]^2 of a view: depth_m, min_m, mean_m, "
           "median_m over the window, valid, clipped, and the move preview.")
      .def("plan_move", &Simulator::PlanMove, py::arg("obs"), py::arg("view"), py::arg("u"),
           py::arg("v"),
           "What move_to would do with that pixel: {execute, theta, theta_deg, rho, reason}.")
      .def("_view", &Simulator::GetView, py::arg("width"), py::arg("height"), py::arg("hfov_deg"),
           py::arg("camera_height_m"), py::arg("yaw_offset") = 0.0, py::arg("right_m") = 0.0,
           py::arg("back_m") = 0.0,
           "{'rgb_0', 'depth_0'} of one view of its own size, HFOV and height, turned by "
           "yaw_offset radians (left positive) and moved right_m, back_m in the agent's frame.")
      .def("_step_forward", &Simulator::StepForward, py::arg("amount_m"),
           "One forward step of amount_m metres through the step filter (sliding as the "
           "navmesh query is set); returns whether it collided.")
      .def("_render_seconds", &Simulator::RenderSeconds, py::arg("n"), py::arg("width") = 0,
           py::arg("height") = 0, py::arg("hfov_deg") = 90.0, py::arg("camera_height_m") = 1.25,
           "Benchmark baseline: n renders in C++ at the current pose; seconds.");
  m.def("map_image", &MapImage, py::arg("nodes"), py::arg("path"), py::arg("position"),
        py::arg("yaw"), py::arg("size_px") = 384,
        "The AgenticNav map image B_t as PNG bytes: decision nodes (numbered from 0), the "
        "dense path, the agent's pose.");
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
