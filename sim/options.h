// The `sim:` section of a run config (DESIGN.md section 8): the camera rig
// the agent carries and the limits of one episode. Read here, by sim/, for
// the run, `agnav render`, the HTML report and the benches alike.
//
// Everything in it changes results: all of it is part of the run's
// identity (ToJson).
//
// Thread safety: values.
#pragma once

#include "base/config.h"
#include "base/status.h"
#include "render/camera.h"

namespace agnav::sim {

struct SimOptions {
  render::Rig rig;          // views, width, height, hfov_deg, camera_height_m
  int max_decisions = 25;   // decision steps per episode, [1, 500]
  int max_actions = 500;    // low-level actions per episode (VLN-CE), [1, 5000]
  double max_snap_m = 0.5;  // start poses farther from the navmesh are refused, [0, 100]

  // Ranges as commented; messages name the keys.
  Status Validate() const;
  Json ToJson() const;
  // Reads the keys above from `reader` (absent keys keep their defaults),
  // and validates; the caller finishes `reader`.
  static Result<SimOptions> FromConfig(ConfigReader* reader);
};

}  // namespace agnav::sim
