// The AgenticNav tools from Python: query_depth and plan_move over an
// observation dict at the simulator's rig (members of Simulator, bound with
// it), and the map image B_t, with agent/'s code.
#include "python/binding.h"

#include <cmath>
#include <string>

#include "agent/images.h"
#include "agent/tools.h"
#include "render/renderer.h"

namespace agnav::python {
namespace {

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

}  // namespace

py::dict Simulator::QueryDepth(const py::dict& obs_dict, int view, double u, double v) {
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

py::dict Simulator::PlanMove(const py::dict& obs_dict, int view, double u, double v) {
  const render::Observation obs = ObservationOf(obs_dict, s_->rig);
  CheckPixel(view, u, v);
  agent::MovePlan p;
  {
    py::gil_scoped_release free;
    p = agent::PlanMove(obs, s_->rig, view, u, v, s_->tools);
  }
  return PlanDict(p);
}

void Simulator::CheckPixel(int view, double u, double v) const {
  if (view < 0 || view >= s_->rig.views || !(u >= 0 && u <= 1) || !(v >= 0 && v <= 1)) {
    throw py::value_error("view must be in [0, " + std::to_string(s_->rig.views - 1) +
                          "] and u, v in [0, 1]");
  }
}

void BindTools(py::module_& m) {
  m.def("map_image", &MapImage, py::arg("nodes"), py::arg("path"), py::arg("position"),
        py::arg("yaw"), py::arg("size_px") = 384,
        "The AgenticNav map image B_t as PNG bytes: decision nodes (numbered from 0), the "
        "dense path, the agent's pose.");
}

}  // namespace agnav::python
