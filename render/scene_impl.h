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
    float uv[6];  // corners' UVs (0 when the mesh has none)
    uint32_t material;
    uint32_t pad;
  };
  std::vector<Tri> tris;
  std::vector<uint8_t> tri_colors;  // 9 per triangle or empty
  size_t triangles = 0;
  // 8 words, so the vector shader gathers everything about a material by
  // index: base colour, texture, and that texture's size and first texel.
  struct Mat {
    float base[3];
    int texture;       // -1 = none
    int tex_w, tex_h;  // 0 without a texture
    int tex_offset;    // first texel of the texture in `texels`
    int pad;
  };
  std::vector<Mat> materials;
  struct Tex {
    int w = 0, h = 0;
    int wmask = -1, hmask = -1;  // w - 1 and h - 1 for power-of-two sizes, else -1
    int wshift = -1;             // log2(w) for power-of-two sizes, else -1
    size_t offset = 0;           // first texel in `texels`
  };
  std::vector<Tex> textures;
  std::vector<uint8_t> texels;  // every texture's RGBA texels, one after another

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

inline constexpr int kPacketW = 4, kPacketH = 4;  // 16-ray packets of 4 x 4 pixels
inline constexpr int kStripRows = 8;              // a task shades 8 image rows

// One task's 8 image rows, shaded in cache and then copied into the view in
// whole rows (packets write 4-pixel pieces of four rows each; written
// straight into a large view, those pieces cost more than the shading).
// Rows hold whole packets: the last packet of a row may pass the image edge.
struct StripBuffer {
  int stride = 0;              // pixels a row: the image width rounded up to whole packets
  std::vector<uint32_t> rgbx;  // r | g << 8 | b << 16 a pixel
  std::vector<float> depth;
  void Reset(int width) {
    stride = (width + kPacketW - 1) / kPacketW * kPacketW;
    rgbx.resize(size_t(stride) * kStripRows);
    depth.resize(size_t(stride) * kStripRows);
  }
};

// Bilinear filtering weighs texels in 1/256 steps, as GPU texture units do,
// so the portable and the vector shader compute the same integers:
// per channel, lerp(a, b, f) = (a * (256 - f) + b * f) >> 8 with f in [0, 256],
// first along x in both rows, then along y.
inline int Lerp8(int a, int b, int f) { return (a * (256 - f) + b * f) >> 8; }

// Shades one 16-ray packet whose top-left pixel is (x0, row0) of the strip,
// with AVX2 gathers (8 lanes at a time).
// REQUIRES: the CPU has AVX2 and FMA; the scene has no vertex colours.
void ShadePacketAvx2(const RenderScene::Impl& s, bool headlight, int x0, int row0,
                     const RTCRayHit16& rh, const int* valid, StripBuffer* strip);

// rgb[0 .. 3n) = the low three bytes of each of rgbx[0 .. n).
inline void PackRgb(const uint32_t* rgbx, int n, uint8_t* rgb) {
  for (int i = 0; i < n; ++i) {
    rgb[3 * i] = static_cast<uint8_t>(rgbx[i]);
    rgb[3 * i + 1] = static_cast<uint8_t>(rgbx[i] >> 8);
    rgb[3 * i + 2] = static_cast<uint8_t>(rgbx[i] >> 16);
  }
}
// The same with byte shuffles. REQUIRES: AVX2.
void PackRgbAvx2(const uint32_t* rgbx, int n, uint8_t* rgb);

}  // namespace agnav::render
