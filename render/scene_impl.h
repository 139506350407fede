// Internal to render/: the shading data of a RenderScene, shared by the
// scalar shader (renderer.cc) and the AVX2 one (shade_avx2.cc).
#pragma once

#include <embree3/rtcore.h>

#include <cstdint>
#include <vector>

#include "render/renderer.h"

namespace agnav::render {

// Decoded textures and a copy of the per-vertex shading data.
struct RenderScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  // Shading data laid out per triangle, so a hit touches one cache line:
  // the three corners' UVs (6 floats) and, for coloured meshes, RGB colours.
  struct alignas(32) Tri {
    float uv[6];        // corners' UVs (0 when the mesh has none)
    uint32_t material;
    uint32_t pad;
  };
  std::vector<Tri> tris;
  std::vector<uint8_t> tri_colors; // 9 per triangle or empty
  size_t triangles = 0;
  // 8 words, so the vector shader gathers everything about a material by
  // index: base colour, texture, and that texture's size and first texel.
  struct Mat {
    float base[3];
    int texture;      // -1 = none
    int tex_w, tex_h; // 0 without a texture
    int tex_offset;   // first texel of the texture in `texels`
    int pad;
  };
  std::vector<Mat> materials;
  struct Tex {
    int w = 0, h = 0;
    int wmask = -1, hmask = -1;  // w - 1 and h - 1 for power-of-two sizes, else -1
    size_t offset = 0;           // first texel in `texels`
  };
  std::vector<Tex> textures;
  std::vector<uint8_t> texels;   // every texture's RGBA texels, one after another

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};


inline constexpr int kPacketW = 4, kPacketH = 4;  // 16-ray packets of 4 x 4 pixels

// Shades one 16-ray packet into `view` with AVX2 gathers (8 lanes at a time).
// REQUIRES: the CPU has AVX2 and FMA; the scene has no vertex colours.
// `stream` writes full output rows with non-temporal stores.
void ShadePacketAvx2(const RenderScene::Impl& s, bool headlight, bool stream, int x0, int y0, int width,
                     const RTCRayHit16& rh, const int* valid, View* view);

}  // namespace agnav::render
