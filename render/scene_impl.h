// Internal to render/: the shading data of a RenderScene, shared by the
// scalar shader (renderer.cc) and the AVX2 one (shade_avx2.cc).
#pragma once

#include <embree3/rtcore.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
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
    // Level-0 texel area per square metre of this triangle (UV area x
    // texture size / world area); 0 without a texture. Picks the mip level.
    float texel_density;
  };
  std::vector<Tri> tris;
  std::vector<uint8_t> tri_colors;  // 9 per triangle or empty
  size_t triangles = 0;
  // 8 words, so the vector shader gathers everything about a material by
  // index: base colour, texture, and that texture's level-0 size, first
  // texel and number of mip levels.
  struct Mat {
    float base[3];
    int texture;       // -1 = none
    int tex_w, tex_h;  // 0 without a texture
    int tex_offset;    // first texel of the texture in `texels`
    int levels;        // mip levels (1 without a texture)
  };
  std::vector<Mat> materials;
  // Textures are mipmapped: level l is max(1, w >> l) x max(1, h >> l),
  // each texel the rounded mean of (up to) four of level l - 1, down to 1 x 1
  // or kMaxMipLevels levels.
  static constexpr int kMaxMipLevels = 16;
  struct Level {
    int w = 0, h = 0;
    int wmask = -1, hmask = -1;  // w - 1 and h - 1 for power-of-two sizes, else -1
    int wshift = -1;             // log2(w) for power-of-two sizes, else -1
    size_t offset = 0;           // first texel in `texels`
  };
  struct Tex {
    int levels = 0;
    Level level[kMaxMipLevels];
  };
  std::vector<Tex> textures;
  // First texel of level l of texture t at [t * kMaxMipLevels + l] (for the vector shader's
  // gathers).
  std::vector<int> level_offsets;
  std::vector<uint8_t> texels;  // every level of every texture, RGBA, one after another

  Impl() = default;
  // It owns the Embree handles: a copy would release them twice.
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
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

// Trilinear filtering weighs texels in 1/256 steps, as GPU texture units do,
// so the portable and the vector shader compute the same integers:
// per channel, lerp(a, b, f) = (a * (256 - f) + b * f) >> 8 with f in [0, 256],
// first along x in both rows, then along y, then between the two mip levels.
inline int Lerp8(int a, int b, int f) { return (a * (256 - f) + b * f) >> 8; }

// The mip level of a hit, in 1/256ths, from its pixel footprint (as GPUs
// pick it from UV derivatives): the pixel's area on the surface in level-0
// texels, t^2 * pixel_area * |n| / |n . d| * texel_density for z-depth t,
// normal n and ray direction d (z = -1 in the camera frame), and
// level = log2(sqrt(area)). Both shaders pass a = area^2 (no square root)
// and take log2(a) piecewise-linearly between powers of two (the exponent
// and top mantissa bits of a's float), so they get the same integer.
// Clamped to [0, (levels - 1) * 256]: level 0 when magnified, the coarsest
// at grazing angles (n . d = 0 gives inf or NaN, whose bits clamp high).
inline int MipLevel256(float a, int levels) {
  uint32_t bits;
  std::memcpy(&bits, &a, sizeof bits);
  int l = (static_cast<int>(bits >> 15) - 127 * 256) >> 2;
  return std::min(std::max(l, 0), (levels - 1) * 256);
}

// What a packet's shading needs beyond the scene and the hits.
struct ShadeParams {
  bool headlight = false;
  float pixel_area = 0;  // a pixel's area on the plane at z-depth 1
  float max_depth = 10;  // depth is clipped here, as Habitat's depth sensor clips it
};

// How far a ray is traced: far enough for any house, so every surface the
// camera sees is drawn (a wall 28 m down a hall included); depth is then
// clipped to max_depth, and only a ray that meets nothing reads 0.
inline constexpr float kRayFar = 1.0e4f;

// Shades one 16-ray packet whose top-left pixel is (x0, row0) of the strip,
// with AVX2 gathers (8 lanes at a time).
// REQUIRES: the CPU has AVX2 and FMA; the scene has no vertex colours.
void ShadePacketAvx2(const RenderScene::Impl& s, const ShadeParams& params, int x0, int row0,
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
