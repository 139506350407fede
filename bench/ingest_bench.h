// `agnav bench ingest`: what ingest costs and what a pack saves.
//
// For each scene file: source bytes, pack bytes, ingest seconds, and the time
// to load the scene from its pack vs the time Assimp needs to import the
// source with the same post-processing, measured in the same run
// (load_speedup = assimp_import_s / pack_load_s, medians over repeated runs).
#pragma once

#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"

namespace agnav::bench {

struct BenchIngestInput {
  std::string path;
  std::string up = "y";
  std::string label;  // e.g. "synth_1M"
};

struct BenchIngestOptions {
  std::vector<BenchIngestInput> inputs;
  std::string work_dir;       // scratch dataset; created, left for inspection
  int repeats = 3;            // at least this many timed runs of each step
  double min_seconds = 0.25;  // and keep timing loads until this much time has passed
};

Result<Json> BenchIngest(const BenchIngestOptions& options);

}  // namespace agnav::bench
