// Writing rendered views: RGB PNG, 16-bit depth PNG in millimetres (0 =
// invalid, 65535 = 65.535 m cap) and a coloured depth preview.
#pragma once

#include <string>
#include <vector>

#include "base/status.h"
#include "render/renderer.h"

namespace agnav::render {

std::vector<uint16_t> DepthToMillimetres(const View& view);
// Turbo-like colour map of depth in [0, max_depth_m]; invalid pixels black.
std::vector<uint8_t> DepthPreview(const View& view, double max_depth_m);

struct WrittenView {
  std::string rgb, depth, preview;
};
// Writes view_<k>_rgb.png, view_<k>_depth.png, view_<k>_depth_preview.png into `dir`.
Result<std::vector<WrittenView>> WriteObservation(const Observation& obs, const std::string& dir,
                                                  double max_depth_m);

}  // namespace agnav::render
