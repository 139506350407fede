// agnav.Simulator: one loaded scene with agnav's rig; the agent's state,
// its RGB-D observations as numpy arrays, Habitat's discrete actions and
// move_to as the harness executes it (its tools: bind_tools.cc).
#include "python/binding.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "base/status.h"
#include "nav/motion.h"
#include "render/renderer.h"
#include "sim/scene_session.h"

namespace agnav::python {
namespace {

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

}  // namespace

Simulator::Simulator(Dataset& dataset, const std::string& scene_id, int views, int width,
                     int height, double hfov_deg, double camera_height_m, bool headlight,
                     double max_depth_m, int threads)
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

void Simulator::SetAgentState(const PointArg& position, std::optional<double> yaw,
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

py::tuple Simulator::GetAgentState() const {
  SceneLock lock(s_->mu);
  return py::make_tuple(
      py::make_tuple(s_->pose.position[0], s_->pose.position[1], s_->pose.position[2]),
      s_->pose.yaw);
}

py::dict Simulator::GetObservations() { return RenderDict(s_->rig); }

py::dict Simulator::GetView(int width, int height, double hfov_deg, double camera_height_m,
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

bool Simulator::StepForward(double amount_m) {
  if (!std::isfinite(amount_m) || amount_m < 0 || amount_m > 100) {
    throw py::value_error("a forward step must be in [0, 100] metres");
  }
  SceneLock lock(s_->mu);
  const Vec3 to = s_->pose.position + amount_m * Forward(s_->pose.yaw);
  const nav::StepResult r = s_->query->TryStep(s_->pose.position, to);
  s_->pose.position = r.position;
  return r.collided;
}

bool Simulator::Step(const std::string& action) {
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

py::dict Simulator::MoveTo(double theta, double rho) {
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

double Simulator::RenderSeconds(int n, int width, int height, double hfov_deg,
                                double camera_height_m) {
  const render::Rig rig = width > 0 ? OneView(width, height, hfov_deg, camera_height_m) : s_->rig;
  GilFreeLock lock(s_->mu);
  render::Observation obs;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) s_->renderer->RenderInto(rig, s_->pose, &obs);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<double> Simulator::GoalDistances(const std::vector<Vec3>& points,
                                             const std::vector<Vec3>& goals) {
  GilFreeLock lock(s_->mu);
  std::vector<double> out;
  for (const Vec3& p : points) {
    nav::GeodesicPath g = s_->query->Geodesic(p, goals);
    out.push_back(g.reachable ? g.distance_m : std::numeric_limits<double>::infinity());
  }
  return out;
}

Vec3 Simulator::Snapped(const Vec3& p) {
  SceneLock lock(s_->mu);
  const nav::Snap s = s_->query->SnapPoint(p);
  return s.found ? s.point : p;
}

py::dict Simulator::RenderDict(const render::Rig& rig) {
  render::Observation obs;
  {
    GilFreeLock lock(s_->mu);
    obs = s_->renderer->Render(rig, s_->pose);
  }
  return ObservationDict(std::move(obs));
}

render::Rig Simulator::OneView(int width, int height, double hfov_deg, double camera_height_m) {
  render::Rig rig;
  rig.views = 1;
  rig.camera.width = width;
  rig.camera.height = height;
  rig.camera.hfov_deg = hfov_deg;
  rig.camera_height_m = camera_height_m;
  if (Status st = rig.Validate(); !st.ok()) Raise(st);
  return rig;
}

void BindSimulator(py::module_& m) {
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
}

}  // namespace agnav::python
