// `agnav bench render`: full textured RGB-D rendering vs raw Embree packet
// tracing of exactly the same rays, in one run, at 1 and 2 threads.
#pragma once

#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "render/renderer.h"

namespace agnav::bench {

struct RenderBenchOptions {
  render::Rig rig;          // default: 4 views of 512 x 512, HFOV 90
  std::vector<Pose> poses;  // cycled through; at least one
  std::vector<int> threads = {1, 2};
  double min_seconds = 1.0;  // per measurement; RGB-D and raw observations alternate
  bool headlight = false;
};

// Keys: rays_per_s.{rgbd_1t, rgbd_2t, raw_1t, raw_2t}, rgbd_over_raw_{1t,2t},
// observation_ms_{1t,2t} (median time of one full observation), hit_fraction.
Result<Json> BenchRender(const render::RenderScene& scene, const RenderBenchOptions& options);

}  // namespace agnav::bench
