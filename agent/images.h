// What the model sees, encoded deterministically (fixed encoder settings, so
// the same state gives the same request bytes and the same cache key): the
// RGB views as JPEG, and the map image B_t of agentic memory as PNG.
//
// Thread safety: free functions.
#pragma once

#include <string>
#include <vector>

#include "agent/tools.h"
#include "base/geometry.h"
#include "base/status.h"
#include "render/renderer.h"

namespace agnav::agent {

// A numbered circle drawn on a view (harness.action: candidates).
struct Marker {
  double u = 0, v = 0;  // centre, in [0, 1]^2 of the image
  int label = 0;
};

// The numbered markers of `candidates` (harness.action: candidates), per
// view of a `views`-view rig: candidate i is labelled i.
std::vector<std::vector<Marker>> CandidateMarkers(const std::vector<Candidate>& candidates,
                                                  int views);

// Baseline JPEG of a view's RGB at `quality` in [1, 100] (no optimisation
// passes, no progressive scan), with `markers` drawn on it.
Result<std::string> EncodeJpeg(const render::View& view, int quality,
                               const std::vector<Marker>& markers = {});

// The depth of a view as an 8-bit grey PNG: 255 at 0 m down to 0 at
// `max_depth_m` and beyond; 0 where the depth is invalid.
Result<std::string> EncodeDepthPng(const render::View& view, double max_depth_m);

// The map image B_t: a top-down picture of the trajectory so far, +X to the
// right and -Z (north) up, decision nodes drawn as numbered circles (node i =
// decision step i, the numbering recall() takes), the dense path between
// them, the current pose with a heading arrow, and a metre scale bar. It shows
// only what the agent did: no goal, no geometry it has not seen.
struct MapImageOptions {
  int size_px = 384;        // square, [64, 4096]
  double min_extent_m = 6;  // the smallest area shown (m), so a short path is not blown up
};
struct MapInput {
  std::vector<Vec3> nodes;  // pose at each decision step so far, oldest first
  std::vector<Vec3> path;   // dense path, start first
  Pose pose;                // now
};
Result<std::string> DrawMapImage(const MapInput& input, const MapImageOptions& options);

}  // namespace agnav::agent
