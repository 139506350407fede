// The geometric half of the AgenticNav tools (paper section 3, DESIGN.md
// section 4): depth queries with their action preview, and the move_to
// planner with its safety check. Pure functions of one observation.
//
// Frames: the agent frame is the world frame translated to the agent base and
// turned by -yaw: x right, y up (height above the base), the agent looks
// along -z. theta is a yaw change, positive = left; rho is metres forward.
//
// Thread safety: free functions over values.
#pragma once

#include <algorithm>

#include <span>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "render/camera.h"
#include "render/renderer.h"

namespace agnav::agent {

struct ToolConfig {
  double step_m = 0.25;         // Delta: rho is a multiple of it, (0, 5]
  double rho_max_m = 3.0;       // rho clipping, [step_m, 50]
  double margin_m = 0.5;        // stop this short of the target, [0, 10]
  double body_min_m = 0.1;      // obstacle band above the floor, [0, body_max_m)
  double body_max_m = 1.5;      //   (the agent's height)
  double agent_radius_m = 0.1;  // corridor half width, [0, 2]
  int window = 5;               // depth statistics over window x window pixels, odd, [1, 31]

  Status Validate() const;
  Json ToJson() const;
  static Result<ToolConfig> FromConfig(ConfigReader* reader);  // the caller finishes it
};

// Pixel (i, j) under (u, v) in [0, 1]^2 of a width x height image.
struct Pixel {
  int x = 0, y = 0;
};
Pixel PixelAt(const render::PinholeCamera& camera, double u, double v);

// Why move_to (or its preview) refused a pixel. Values are stored: never renumber.
enum class Reselect {
  kNone = 0,
  kOutOfRange = 1,    // view or (u, v) outside its range
  kInvalidDepth = 2,  // no surface there (depth 0: sky, a hole, beyond max depth)
  kTooShort = 3,      // rho < step_m after the margin
  kBlocked = 4,       // a body-height point in the swept corridor
};
const char* ReselectName(Reselect r);

struct MovePlan {
  Reselect reselect = Reselect::kNone;  // kNone: Execute(theta, rho)
  double theta = 0;                     // radians, left positive, (-pi, pi]
  double rho = 0;                       // metres, a multiple of step_m in [0, rho_max_m]
  double target_distance_m = 0;         // ground-plane distance of the back-projected target
  double blocked_at_m = 0;              // kBlocked: distance of the nearest blocking point along b
  Vec3 target_agent = Vec3::Zero();     // back-projected target, agent frame
  bool execute() const { return reselect == Reselect::kNone; }
  std::string Describe() const;  // "Execute(theta=12.3 deg, rho=1.75 m)" or the Reselect reason
};

// The obstacles of the safety check: the valid depth pixels of every view
// back-projected, those with a height above the agent base in [body_min_m,
// body_max_m] and within reach of any corridor tested over them (move_to's,
// rho_max_m + agent_radius_m ahead, and the candidate proposer's, rho_max_m
// + margin_m ahead, agent_radius_m to either side), as agent-frame
// ground-plane points. A pixel column's
// points lie on one ray from the agent, so only each column's nearest point
// can be a first blocker: that one is kept (tools.cc says why this is exact),
// in a grid of 0.1 m cells, so a corridor test visits only the cells it
// crosses. Built once per observation and shared by all of its plans; a
// reused BodyPoints allocates nothing once its buffers have grown.
class BodyPoints {
 public:
  void Build(const render::Observation& obs, const render::Rig& rig, const ToolConfig& config);
  // The same in parts, so views can be collected on several threads:
  // Prepare, then CollectView once for every view (distinct views may run
  // concurrently), then nothing else until all have returned.
  void Prepare(const render::Observation& obs, const ToolConfig& config);
  void CollectView(const render::Observation& obs, int view, const render::Rig& rig,
                   const ToolConfig& config);
  // The nearest distance along b_theta = (-sin theta, -cos theta) of a point
  // with 0 < q.b < length and |q.l| < radius (l = (cos theta, -sin theta));
  // +inf when there is none.
  double FirstBlocker(double theta, double length, double radius) const;
  size_t size() const;

 private:
  static constexpr double kCell = 0.1;  // metres
  struct Grid {
    std::vector<double> raw;      // (x, z) pairs as collected
    std::vector<uint32_t> cell;   // the cell of each raw point
    std::vector<uint32_t> start;  // cell c holds points [start[c], start[c + 1]) of xz
    std::vector<double> xz;       // (x, z) pairs sorted by cell
    std::vector<float> col_min;   // per column: the nearest body-band depth
  };
  // The grid row or column of an agent-frame coordinate (one function for
  // collecting and for visiting, so a point is found in the cells it was put in).
  int CellOf(double v) const {
    return std::clamp(static_cast<int>((v + reach_) * (1 / kCell)), 0, side_ - 1);
  }
  double reach_ = 0;
  int side_ = 0;  // cells per grid side
  std::vector<Grid> grids_;
};

// The action move_to(view, u, v) would take: back-projection, theta, rho,
// and the safety check against `body` (built from `obs`).
MovePlan PlanMove(const render::Observation& obs, const render::Rig& rig, const BodyPoints& body,
                  int view, double u, double v, const ToolConfig& config);
// The same, collecting the body-height points itself (one-off calls, tests).
MovePlan PlanMove(const render::Observation& obs, const render::Rig& rig, int view, double u,
                  double v, const ToolConfig& config);

// Table 3's "waypoint predictor" row (harness.action: candidates): a
// geometric, non-learned stand-in for a learned waypoint predictor that
// proposes a few moves for the model to pick by id. Over azimuth bins of
// bin_deg around the agent (where a view sees), the free distance is the
// longest multiple of step_m up to rho_max_m whose corridor (agent radius,
// plus the margin ahead) holds no body-height point and whose floor point is
// in sight (the surface seen at its pixel lies between 0.5 m below the
// agent's base and body_min_m above it: not a hole or a drop, not an
// obstacle); non-maximum suppression then keeps the longest free
// directions at least nms_deg apart, at most max_candidates, ordered by
// angle (ahead first, then turning left). Like a waypoint predictor's
// candidates they are shown on the views and executed as (theta, rho).
struct CandidateOptions {
  int max_candidates = 5;  // [1, 32]
  double bin_deg = 3;      // (0, 45]
  double nms_deg = 15;     // [0, 180]
};
struct Candidate {
  int view = 0;
  double u = 0, v = 0;  // where its floor point shows in `view` (the marker)
  double theta = 0;     // radians, left positive
  double rho = 0;       // metres, a multiple of step_m
};
std::vector<Candidate> ProposeCandidates(const render::Observation& obs, const render::Rig& rig,
                                         const BodyPoints& body, const ToolConfig& config,
                                         const CandidateOptions& options);

struct DepthSample {
  bool in_range = false;                       // view and (u, v) valid
  double depth_m = 0;                          // at the pixel; 0 = invalid
  int valid = 0;                               // valid depths in the window
  double min_m = 0, mean_m = 0, median_m = 0;  // over the valid ones (0 when none)
  MovePlan preview;                            // what move_to would do with this pixel
};

DepthSample QueryDepth(const render::Observation& obs, const render::Rig& rig,
                       const BodyPoints& body, int view, double u, double v,
                       const ToolConfig& config);
DepthSample QueryDepth(const render::Observation& obs, const render::Rig& rig, int view, double u,
                       double v, const ToolConfig& config);

}  // namespace agnav::agent
