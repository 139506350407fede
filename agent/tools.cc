#include "agent/tools.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>

#include "nav/motion.h"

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

}  // namespace

void BodyPoints::Build(const render::Observation& obs, const render::Rig& rig,
                       const ToolConfig& c) {
  Prepare(obs, c);
  // One view after another (on two threads they were no faster: the scatter
  // into cells is memory-bound); the harness overlaps them with encoding.
  for (size_t k = 0; k < obs.views.size(); ++k) CollectView(obs, static_cast<int>(k), rig, c);
}

void BodyPoints::Prepare(const render::Observation& obs, const ToolConfig& c) {
  // Far enough for every corridor tested over these points: move_to's
  // (rho_max + radius ahead) and the candidate proposer's (rho_max + margin
  // ahead), each radius wide. One reach for both: the proposer collected to
  // 3.1 m but tested to 3.5 m, so its margin failed near walls.
  reach_ = std::hypot(c.rho_max_m + std::max(c.agent_radius_m, c.margin_m), c.agent_radius_m);
  side_ = static_cast<int>(std::ceil(2 * reach_ / kCell));
  grids_.resize(obs.views.size());
}

size_t BodyPoints::size() const {
  size_t n = 0;
  for (const Grid& g : grids_) n += g.xz.size() / 2;
  return n;
}

void BodyPoints::CollectView(const render::Observation& obs, int k, const render::Rig& rig,
                             const ToolConfig& c) {
  const render::View& view = obs.views[k];
  Grid* g = &grids_[k];
  g->raw.clear();
  g->cell.clear();
  const double reach2 = reach_ * reach_;
  const double tx = rig.camera.TanHalfH(), ty = rig.camera.TanHalfV();
  // The view's yaw on the ground plane (x, z): YawRotation's x and z rows.
  const double yaw = rig.ViewYaw(k), cs = std::cos(yaw), sn = std::sin(yaw);
  Eigen::Matrix2d turn;
  turn << cs, sn,  //
      -sn, cs;
  // All pixels of a column share one azimuth on the ground plane (the rig
  // has no pitch or roll): their points lie on one ray from the agent, at
  // ground distance depth * sqrt(1 + rx^2). A corridor from the agent that
  // contains a point of that ray contains every nearer point of it, and the
  // nearest is the first blocker along the corridor. So each column keeps
  // only its nearest body-band point: exact, and a few thousand points a
  // step instead of hundreds of thousands (walls fill whole columns).
  //
  // Cheap float bounds on the depth per row (height is linear in depth
  // along a row) reject floor and ceiling pixels first; they are widened by
  // 1e-5, so they only pre-filter: the exact double test decides.
  constexpr double kSlack = 1e-5;
  g->col_min.assign(view.width, INFINITY);
  const double below = c.body_min_m - rig.camera_height_m,
               above = c.body_max_m - rig.camera_height_m;
  for (int y = 0; y < view.height; ++y) {
    const double ry = (1 - 2 * (y + 0.5) / view.height) * ty;  // camera-frame y per unit depth
    // Depths with body_min <= camera_height + ry * d <= body_max.
    double lo = 0, hi = reach_;
    if (ry > 0) {
      lo = std::max(lo, below / ry);
      hi = std::min(hi, above / ry);
    } else if (ry < 0) {
      lo = std::max(lo, above / ry);
      hi = std::min(hi, below / ry);
    } else if (below > 0 || above < 0) {
      continue;  // the camera's own height is outside the band
    }
    if (lo > hi) continue;
    const float lo_f = static_cast<float>(lo * (1 - kSlack));
    const float hi_f = static_cast<float>(hi * (1 + kSlack));
    const float* row = &view.depth[size_t(y) * view.width];
    float* col_min = g->col_min.data();
    for (int x = 0; x < view.width; ++x) {
      const float d = row[x];
      if (!(d > 0 && d >= lo_f && d <= hi_f && d < col_min[x])) continue;
      const double h = ry * d + rig.camera_height_m;
      if (h >= c.body_min_m && h <= c.body_max_m) col_min[x] = d;
    }
  }
  for (int x = 0; x < view.width; ++x) {
    const double d = g->col_min[x];
    if (!(d < INFINITY)) continue;
    // Camera point (rx d, ry d, -d) turned by the view's yaw into the agent frame.
    const Eigen::Vector2d a = turn * Eigen::Vector2d((2 * (x + 0.5) / view.width - 1) * tx * d, -d);
    if (a.squaredNorm() >= reach2) continue;  // beyond every corridor
    g->raw.push_back(a.x());
    g->raw.push_back(a.y());
    g->cell.push_back(static_cast<uint32_t>(CellOf(a.y()) * side_ + CellOf(a.x())));
  }
  // Counting sort by cell; `cell` then serves as each cell's write cursor.
  g->start.assign(size_t(side_) * side_ + 1, 0);
  for (uint32_t cell : g->cell) ++g->start[cell + 1];
  for (size_t i = 1; i < g->start.size(); ++i) g->start[i] += g->start[i - 1];
  g->xz.resize(g->raw.size());
  for (size_t i = 0; i < g->cell.size(); ++i) {
    const uint32_t slot = g->start[g->cell[i]]++;
    g->xz[2 * slot] = g->raw[2 * i];
    g->xz[2 * slot + 1] = g->raw[2 * i + 1];
  }
  // start[c] now holds the end of cell c: shift back.
  for (size_t i = g->start.size() - 1; i > 0; --i) g->start[i] = g->start[i - 1];
  g->start[0] = 0;
}

double BodyPoints::FirstBlocker(double theta, double length, double radius) const {
  // The corridor's frame on the ground plane (x, z): forward and to the right.
  const Eigen::Vector2d forward(-std::sin(theta), -std::cos(theta));
  const Eigen::Vector2d right(std::cos(theta), -std::sin(theta));
  double nearest = INFINITY;
  if (side_ == 0) return nearest;
  // The cells under the corridor's bounding box.
  double x0 = INFINITY, x1 = -INFINITY, z0 = INFINITY, z1 = -INFINITY;
  for (double s : {0.0, length}) {
    for (double t : {-radius, radius}) {
      const Eigen::Vector2d q = s * forward + t * right;
      x0 = std::min(x0, q.x());
      x1 = std::max(x1, q.x());
      z0 = std::min(z0, q.y());
      z1 = std::max(z1, q.y());
    }
  }
  auto cell = [&](double v) { return CellOf(v); };
  for (const Grid& g : grids_) {
    for (int gz = cell(z0); gz <= cell(z1); ++gz) {
      for (int gx = cell(x0); gx <= cell(x1); ++gx) {
        const size_t c = size_t(gz) * side_ + gx;
        for (uint32_t i = g.start[c]; i < g.start[c + 1]; ++i) {
          const Eigen::Map<const Eigen::Vector2d> a(&g.xz[2 * i]);
          const double along = a.dot(forward);
          if (along <= 0 || along >= length) continue;
          if (std::abs(a.dot(right)) >= radius) continue;
          nearest = std::min(nearest, along);
        }
      }
    }
  }
  return nearest;
}

MovePlan PlanMove(const render::Observation& obs, const render::Rig& rig, int view, double u,
                  double v, const ToolConfig& c) {
  BodyPoints body;
  body.Build(obs, rig, c);
  return PlanMove(obs, rig, body, view, u, v, c);
}

MovePlan PlanMove(const render::Observation& obs, const render::Rig& rig, const BodyPoints& body,
                  int view, double u, double v, const ToolConfig& c) {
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
  plan.theta = std::atan2(-p.x(), -p.z());  // Forward(theta) points at it
  plan.target_distance_m = std::hypot(p.x(), p.z());
  const double reach = std::min(c.rho_max_m, std::max(0.0, plan.target_distance_m - c.margin_m));
  // A small epsilon so 1.75 / 0.25 does not floor to 6 through rounding.
  plan.rho = c.step_m * std::floor(reach / c.step_m + 1e-9);
  if (plan.rho < c.step_m) {
    plan.reselect = Reselect::kTooShort;
    return plan;
  }
  const double blocked =
      body.FirstBlocker(plan.theta, plan.rho + c.agent_radius_m, c.agent_radius_m);
  if (std::isfinite(blocked)) {
    plan.reselect = Reselect::kBlocked;
    plan.blocked_at_m = blocked;
  }
  return plan;
}

DepthSample QueryDepth(const render::Observation& obs, const render::Rig& rig, int view, double u,
                       double v, const ToolConfig& c) {
  BodyPoints body;
  body.Build(obs, rig, c);
  return QueryDepth(obs, rig, body, view, u, v, c);
}

DepthSample QueryDepth(const render::Observation& obs, const render::Rig& rig,
                       const BodyPoints& body, int view, double u, double v, const ToolConfig& c) {
  DepthSample s;
  s.preview = PlanMove(obs, rig, body, view, u, v, c);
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

std::vector<Candidate> ProposeCandidates(const render::Observation& obs, const render::Rig& rig,
                                         const BodyPoints& body, const ToolConfig& c,
                                         const CandidateOptions& o) {
  struct Bin {
    int off_ahead;  // bins from straight ahead, either way
    double theta;
    Candidate best;  // rho 0 = nothing free
  };
  std::vector<Bin> bins;
  const int n = static_cast<int>(std::lround(360 / o.bin_deg));
  for (int i = 0; i < n; ++i) {
    const double theta = nav::WrapAngle(i * 2 * M_PI / n);
    Bin bin{std::min(i, n - i), theta, {}};
    const double blocker = body.FirstBlocker(theta, c.rho_max_m + c.margin_m, c.agent_radius_m);
    double free = std::min(c.rho_max_m, blocker - c.margin_m);
    for (double rho = c.step_m * std::floor(free / c.step_m + 1e-9); rho >= c.step_m - 1e-9;
         rho -= c.step_m) {
      // The floor point rho ahead along theta, in the camera's frame (agent
      // frame shifted down by the camera height), and the view that sees it.
      const Vec3 ground = rho * Forward(theta) - rig.camera_height_m * Vec3::UnitY();
      std::optional<std::array<double, 2>> uv;
      int view = -1;
      for (int k = 0; k < rig.views && !uv; ++k) {
        const Vec3 cam = render::RotateY(ground, -rig.ViewYaw(k));
        uv = rig.camera.Project(cam);
        if (uv && ((*uv)[0] < 0 || (*uv)[0] > 1 || (*uv)[1] < 0 || (*uv)[1] > 1)) uv.reset();
        view = k;
      }
      if (!uv) continue;  // out of every view (too near to see the floor)
      const Pixel px = PixelAt(rig.camera, (*uv)[0], (*uv)[1]);
      // The surface seen there must be floor: between kMaxDrop below the
      // agent's base (the navmesh floats up to a cell height above the mesh)
      // and body_min_m above it. Nothing there, or lower, is a hole or a drop.
      constexpr double kMaxDrop = 0.5;
      const double d = obs.views[view].DepthAt(px.x, px.y);
      const double ry = (1 - 2 * (px.y + 0.5) / rig.camera.height) * rig.camera.TanHalfV();
      const double h = rig.camera_height_m + ry * d;
      if (d <= 0 || h < -kMaxDrop || h > c.body_min_m) continue;
      bin.best = {view, (*uv)[0], (*uv)[1], theta, rho};
      break;
    }
    bins.push_back(bin);
  }
  // Longest first, nearest straight ahead on ties, left before right (bins
  // are in left-turn order: the sort is stable), then suppression.
  std::vector<const Bin*> order;
  for (const Bin& b : bins) {
    if (b.best.rho > 0) order.push_back(&b);
  }
  std::stable_sort(order.begin(), order.end(), [](const Bin* a, const Bin* b) {
    if (a->best.rho != b->best.rho) return a->best.rho > b->best.rho;
    return a->off_ahead < b->off_ahead;
  });
  std::vector<Candidate> out;
  const double nms = o.nms_deg * M_PI / 180;
  for (const Bin* b : order) {
    if (static_cast<int>(out.size()) >= o.max_candidates) break;
    bool near = false;
    for (const Candidate& k : out)
      near |= std::abs(nav::WrapAngle(k.theta - b->theta)) < nms - 1e-9;
    if (!near) out.push_back(b->best);
  }
  auto turn_left = [](double theta) { return theta < 0 ? theta + 2 * M_PI : theta; };
  std::sort(out.begin(), out.end(), [&](const Candidate& a, const Candidate& b) {
    return turn_left(a.theta) < turn_left(b.theta);
  });
  return out;
}

}  // namespace agnav::agent
