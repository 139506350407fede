// `agnav bench render` and `agnav bench ingest` inputs: the scenes measured
// and the per-scene measurement (render throughput vs raw Embree packets of
// the same rays, navmesh bake time, geodesic queries/s).
#pragma once

#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "bench/ingest_bench.h"
#include "render/camera.h"
#include "store/dataset.h"

namespace agnav::bench {

struct BenchRenderOptions {
  std::string dataset, scene;             // a scene to measure; empty: the default scenes
  std::string shared = "../shared/data";  // holds the default real scene
  std::string work = "bench-work";        // scratch directory
  int64_t synth_tris = 1'000'000;         // triangles of the default synth scene (0 = none)
  double min_seconds = 1.0;               // per measurement
  int poses = 8;                          // random navigable poses cycled through
  render::Rig rig;
};

// Keys: benchmark, scenes (one object per scene), and the first scene's
// rays_per_s, observation_ms_2t and rgbd_over_raw_2t at the top level.
Result<Json> BenchRender(const BenchRenderOptions& options);

// Writes one synthetic apartment of about `tris` triangles under `work`; returns its .glb.
Result<std::string> WriteBenchSynthScene(const std::string& work, int64_t tris);

// The default inputs of `bench ingest`: a synth scene of `synth_tris` (0 =
// none) and the shared meshes found under `shared` (missing ones are listed
// in *skipped).
Result<std::vector<BenchIngestInput>> DefaultBenchIngestInputs(const std::string& shared,
                                                               const std::string& work,
                                                               int64_t synth_tris,
                                                               std::vector<std::string>* skipped);

}  // namespace agnav::bench
