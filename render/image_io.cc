#include "render/image_io.h"

#include <algorithm>
#include <cmath>

#include "base/file.h"
#include "base/png.h"

namespace agnav::render {

std::vector<uint16_t> DepthToMillimetres(const View& v) {
  std::vector<uint16_t> mm(v.depth.size());
  for (size_t i = 0; i < mm.size(); ++i) {
    mm[i] = static_cast<uint16_t>(std::clamp(std::lround(v.depth[i] * 1000.0), 0L, 65535L));
  }
  return mm;
}

std::vector<uint8_t> DepthPreview(const View& v, double max_depth_m) {
  // A compact polynomial fit of Google's Turbo map.
  auto turbo = [](double t, uint8_t out[3]) {
    t = std::clamp(t, 0.0, 1.0);
    double r =
        0.1357 + t * (4.5974 - t * (42.3277 - t * (130.5887 - t * (150.5666 - t * 58.1375))));
    double g = 0.0914 + t * (2.1856 + t * (4.8052 - t * (14.0195 - t * (4.2109 + t * 2.7747))));
    double b =
        0.1067 + t * (12.5925 - t * (60.1097 - t * (109.0745 - t * (88.5066 - t * 26.8183))));
    out[0] = static_cast<uint8_t>(std::clamp(r, 0.0, 1.0) * 255);
    out[1] = static_cast<uint8_t>(std::clamp(g, 0.0, 1.0) * 255);
    out[2] = static_cast<uint8_t>(std::clamp(b, 0.0, 1.0) * 255);
  };
  std::vector<uint8_t> rgb(v.depth.size() * 3, 0);
  for (size_t i = 0; i < v.depth.size(); ++i) {
    if (v.depth[i] > 0) turbo(v.depth[i] / max_depth_m, &rgb[3 * i]);
  }
  return rgb;
}

Result<std::vector<WrittenView>> WriteObservation(const Observation& obs, const std::string& dir,
                                                  double max_depth_m) {
  RETURN_IF_ERROR(MakeDirs(dir));
  std::vector<WrittenView> out;
  for (size_t k = 0; k < obs.views.size(); ++k) {
    const View& v = obs.views[k];
    WrittenView w;
    std::string base = dir + "/view_" + std::to_string(k);
    w.rgb = base + "_rgb.png";
    w.depth = base + "_depth.png";
    w.preview = base + "_depth_preview.png";
    ASSIGN_OR_RETURN(auto rgb, EncodePng({v.width, v.height, 3, 8}, v.rgb));
    RETURN_IF_ERROR(WriteFileAtomic(w.rgb, rgb));
    std::vector<uint16_t> mm = DepthToMillimetres(v);
    ASSIGN_OR_RETURN(auto depth,
                     EncodePng({v.width, v.height, 1, 16},
                               std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(mm.data()),
                                                        mm.size() * 2)));
    RETURN_IF_ERROR(WriteFileAtomic(w.depth, depth));
    ASSIGN_OR_RETURN(auto prev, EncodePng({v.width, v.height, 3, 8}, DepthPreview(v, max_depth_m)));
    RETURN_IF_ERROR(WriteFileAtomic(w.preview, prev));
    out.push_back(w);
  }
  return out;
}

}  // namespace agnav::render
