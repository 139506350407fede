#include "agent/tools.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace agnav::agent {

Status ToolConfig::Validate() const {
  if (!(step_m > 0 && step_m <= 5)) return Status::InvalidArgument("step_m must be in (0, 5]");
  if (!(rho_max_m >= step_m && rho_max_m <= 50)) {
    return Status::InvalidArgument("rho_max_m must be in [step_m, 50]");
  }
  if (!(margin_m >= 0 && margin_m <= 10))
    return Status::InvalidArgument("margin_m must be in [0, 10]");
  if (!(body_min_m >= 0 && body_min_m < body_max_m && body_max_m <= 5)) {
    return Status::InvalidArgument("body_min_m and body_max_m must satisfy 0 <= min < max <= 5");
  }
  if (!(agent_radius_m >= 0 && agent_radius_m <= 2)) {
    return Status::InvalidArgument("agent_radius_m must be in [0, 2]");
  }
  if (window < 1 || window > 31 || window % 2 == 0) {
    return Status::InvalidArgument("window must be odd and in [1, 31]");
  }
  return Status::Ok();
}

Json ToolConfig::ToJson() const {
  return Json{{"step_m", step_m},         {"rho_max_m", rho_max_m},
              {"margin_m", margin_m},     {"body_min_m", body_min_m},
              {"body_max_m", body_max_m}, {"agent_radius_m", agent_radius_m},
              {"window", window}};
}

Result<ToolConfig> ToolConfig::FromConfig(ConfigReader* r) {
  ToolConfig c;
  RETURN_IF_ERROR(r->Get("step_m", &c.step_m));
  RETURN_IF_ERROR(r->Get("rho_max_m", &c.rho_max_m));
  RETURN_IF_ERROR(r->Get("margin_m", &c.margin_m));
  RETURN_IF_ERROR(r->Get("body_min_m", &c.body_min_m));
  RETURN_IF_ERROR(r->Get("body_max_m", &c.body_max_m));
  RETURN_IF_ERROR(r->Get("agent_radius_m", &c.agent_radius_m));
  RETURN_IF_ERROR(r->Get("window", &c.window));
  RETURN_IF_ERROR(r->InContext(c.Validate()));
  return c;
}

Pixel PixelAt(const render::PinholeCamera& camera, double u, double v) {
  // Pixel i covers [i / W, (i + 1) / W); u = 1 belongs to the last pixel.
  Pixel p;
  p.x = std::clamp(static_cast<int>(std::floor(u * camera.width)), 0, camera.width - 1);
  p.y = std::clamp(static_cast<int>(std::floor(v * camera.height)), 0, camera.height - 1);
  return p;
}

const char* ReselectName(Reselect r) {
  switch (r) {
    case Reselect::kNone:
      return "none";
    case Reselect::kOutOfRange:
      return "out_of_range";
    case Reselect::kInvalidDepth:
      return "invalid_depth";
    case Reselect::kTooShort:
      return "too_short";
    case Reselect::kBlocked:
      return "blocked";
  }
  return "unknown";
}

std::string MovePlan::Describe() const {
  char buf[200];
  switch (reselect) {
    case Reselect::kNone:
      std::snprintf(buf, sizeof(buf), "Execute(theta=%.1f deg, rho=%.2f m)", theta * 180 / M_PI,
                    rho);
      break;
    case Reselect::kOutOfRange:
      std::snprintf(buf, sizeof(buf), "Reselect: out of range (view or u, v outside [0, 1])");
      break;
    case Reselect::kInvalidDepth:
      std::snprintf(buf, sizeof(buf),
                    "Reselect: invalid depth at that pixel (no surface within range)");
      break;
    case Reselect::kTooShort:
      std::snprintf(buf, sizeof(buf),
                    "Reselect: too short (target %.2f m away; a move needs at least one step "
                    "after the stopping margin)",
                    target_distance_m);
      break;
    case Reselect::kBlocked:
      std::snprintf(buf, sizeof(buf), "Reselect: blocked at %.2f m (theta=%.1f deg, rho=%.2f m)",
                    blocked_at_m, theta * 180 / M_PI, rho);
      break;
  }
  return buf;
}

namespace {

bool InRange(const render::Observation& obs, int view, double u, double v) {
  return view >= 0 && view < static_cast<int>(obs.views.size()) && u >= 0 && u <= 1 && v >= 0 &&
         v <= 1 && std::isfinite(u) && std::isfinite(v);
}

// Nearest distance along b of a body-height point inside the corridor
// 0 < q.b < length, |q.l| < radius; +inf when there is none.
double FirstBlocker(std::span<const double> body_xz, double theta, double length,
                    const ToolConfig& c) {
  const double bx = -std::sin(theta), bz = -std::cos(theta);  // forward on the ground plane
  const double lx = std::cos(theta), lz = -std::sin(theta);   // to the right
  double nearest = INFINITY;
  for (size_t i = 0; i + 1 < body_xz.size(); i += 2) {
    const double ax = body_xz[i], az = body_xz[i + 1];
    const double along = ax * bx + az * bz;
    if (along <= 0 || along >= length) continue;
    if (std::abs(ax * lx + az * lz) >= c.agent_radius_m) continue;
    nearest = std::min(nearest, along);
  }
  return nearest;
}

}  // namespace

void BodyHeightPoints(const render::Observation& obs, const render::Rig& rig, const ToolConfig& c,
                      std::vector<double>* xz) {
  xz->clear();
  const double tx = rig.camera.TanHalfH(), ty = rig.camera.TanHalfV();
  for (int k = 0; k < static_cast<int>(obs.views.size()); ++k) {
    const render::View& view = obs.views[k];
    const double yaw = rig.ViewYaw(k), cs = std::cos(yaw), sn = std::sin(yaw);
    for (int y = 0; y < view.height; ++y) {
      const double ry = (1 - 2 * (y + 0.5) / view.height) * ty;  // camera-frame y per unit depth
      const float* row = &view.depth[size_t(y) * view.width];
      for (int x = 0; x < view.width; ++x) {
        const double d = row[x];
        if (d <= 0) continue;
        const double h = ry * d + rig.camera_height_m;
        if (h < c.body_min_m || h > c.body_max_m) continue;
        // Camera point (rx d, ry d, -d) turned by the view's yaw into the agent frame.
        const double cx = (2 * (x + 0.5) / view.width - 1) * tx * d, cz = -d;
        xz->push_back(cs * cx + sn * cz);
        xz->push_back(-sn * cx + cs * cz);
      }
    }
  }
}

MovePlan PlanMove(const render::Observation& obs, const render::Rig& rig, int view, double u,
                  double v, const ToolConfig& c) {
  std::vector<double> body;
  BodyHeightPoints(obs, rig, c, &body);
  return PlanMove(obs, rig, body, view, u, v, c);
}

MovePlan PlanMove(const render::Observation& obs, const render::Rig& rig,
                  std::span<const double> body_xz, int view, double u, double v,
                  const ToolConfig& c) {
  MovePlan plan;
  if (!InRange(obs, view, u, v)) {
    plan.reselect = Reselect::kOutOfRange;
    return plan;
  }
  Pixel px = PixelAt(rig.camera, u, v);
  const double d = obs.views[view].DepthAt(px.x, px.y);
  if (!(d > 0)) {
    plan.reselect = Reselect::kInvalidDepth;
    return plan;
  }
  // p = T_k (d K^-1 [x, y, 1]) at the pixel's centre.
  const double cu = (px.x + 0.5) / rig.camera.width, cv = (px.y + 0.5) / rig.camera.height;
  plan.target_agent = rig.ToAgent(view, rig.camera.BackProject(cu, cv, d));
  const Vec3& p = plan.target_agent;
  plan.theta = std::atan2(-p[0], -p[2]);
  plan.target_distance_m = std::hypot(p[0], p[2]);
  const double reach = std::min(c.rho_max_m, std::max(0.0, plan.target_distance_m - c.margin_m));
  // A small epsilon so 1.75 / 0.25 does not floor to 6 through rounding.
  plan.rho = c.step_m * std::floor(reach / c.step_m + 1e-9);
  if (plan.rho < c.step_m) {
    plan.reselect = Reselect::kTooShort;
    return plan;
  }
  const double blocked = FirstBlocker(body_xz, plan.theta, plan.rho + c.agent_radius_m, c);
  if (std::isfinite(blocked)) {
    plan.reselect = Reselect::kBlocked;
    plan.blocked_at_m = blocked;
  }
  return plan;
}

DepthSample QueryDepth(const render::Observation& obs, const render::Rig& rig, int view, double u,
                       double v, const ToolConfig& c) {
  std::vector<double> body;
  BodyHeightPoints(obs, rig, c, &body);
  return QueryDepth(obs, rig, body, view, u, v, c);
}

DepthSample QueryDepth(const render::Observation& obs, const render::Rig& rig,
                       std::span<const double> body_xz, int view, double u, double v,
                       const ToolConfig& c) {
  DepthSample s;
  s.preview = PlanMove(obs, rig, body_xz, view, u, v, c);
  if (!InRange(obs, view, u, v)) return s;
  s.in_range = true;
  const render::View& img = obs.views[view];
  Pixel px = PixelAt(rig.camera, u, v);
  s.depth_m = img.DepthAt(px.x, px.y);
  float window[31 * 31];
  int n = 0;
  const int r = c.window / 2;
  for (int y = std::max(0, px.y - r); y <= std::min(img.height - 1, px.y + r); ++y) {
    for (int x = std::max(0, px.x - r); x <= std::min(img.width - 1, px.x + r); ++x) {
      float d = img.DepthAt(x, y);
      if (d > 0) window[n++] = d;
    }
  }
  s.valid = n;
  if (n > 0) {
    std::sort(window, window + n);
    double sum = 0;
    for (int i = 0; i < n; ++i) sum += window[i];
    s.min_m = window[0];
    s.mean_m = sum / n;
    s.median_m = n % 2 ? window[n / 2] : 0.5 * (window[n / 2 - 1] + window[n / 2]);
  }
  return s;
}

}  // namespace agnav::agent
