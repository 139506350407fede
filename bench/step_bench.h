// `agnav bench step`: where a decision step's time goes, the harness's own
// stages against rendering, measured in one run: render, the safety check's
// body-height points, image encoding (JPEG views), the map image, the tools
// (depth queries, move_to planning, motion, path distances), the cache
// lookup (the key envelope with its image hashes, an SQLite read and write)
// and the SQLite commit of the step. The policy is the oracle, so no network
// time is in it; its own planning is reported apart.
#pragma once

#include <string>

#include "base/config.h"
#include "base/status.h"
#include "render/camera.h"

namespace agnav::bench {

struct BenchStepOptions {
  std::string work = "bench-work";  // scratch directory (dataset, run store, cache)
  int64_t synth_tris = 1'000'000;   // the synthetic apartment measured
  int episodes = 6;                 // oracle episodes run
  int threads = 0;                  // render threads (0 = all cores)
  render::Rig rig;                  // default: 4 views of 512 x 512
};

// Keys: steps, per_step_ms.{render, views (safety points and images, on the
// render threads), map, tools, cache_lookup, commit, oracle_policy}, harness_ms_per_step,
// harness_over_render.
Result<Json> BenchStep(const BenchStepOptions& options);

}  // namespace agnav::bench
