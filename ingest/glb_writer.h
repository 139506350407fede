// A small binary glTF 2.0 (.glb) writer for the synthetic dataset generator:
// triangle primitives with positions, normals and UVs, one primitive per
// material, PBR base colour factors and embedded PNG base-colour textures,
// each sampled with its material's sampler (by default REPEAT wrapping and
// trilinear filtering). Y-up, metres, as the glTF spec says.
//
// Output is a pure function of the input: the same GlbScene gives the same
// bytes (no timestamps, fixed key order).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "base/status.h"

namespace agnav::ingest {

struct GlbPrimitive {
  std::vector<float> positions;   // 3 per vertex
  std::vector<float> normals;     // 3 per vertex
  std::vector<float> uvs;         // 2 per vertex, glTF convention (v = 0 at the top image row)
  std::vector<uint32_t> indices;  // 3 per triangle, counter-clockwise
  int material = 0;
};

struct GlbMaterial {
  std::string name;
  std::array<float, 4> base_color = {1, 1, 1, 1};
  int texture = -1;  // index into GlbScene::png_images
  // The texture's glTF sampler, as GL enum values (glTF 2.0 §5.26); 0 leaves
  // a filter out (undefined: readers filter trilinearly).
  int wrap_s = 10497, wrap_t = 10497;  // REPEAT (33071 CLAMP_TO_EDGE, 33648 MIRRORED_REPEAT)
  int mag_filter = 9729;               // LINEAR (9728 NEAREST)
  int min_filter = 9987;               // LINEAR_MIPMAP_LINEAR (9728 .. 9987)
};

struct GlbScene {
  std::string generator = "agnav synth";
  std::vector<GlbPrimitive> primitives;
  std::vector<GlbMaterial> materials;
  std::vector<std::vector<uint8_t>> png_images;
};

std::vector<uint8_t> WriteGlb(const GlbScene& scene);

}  // namespace agnav::ingest
