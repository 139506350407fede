// Internal to render/: the shading data of a RenderScene, shared by the
// scalar shader (renderer.cc) and the AVX2 one (shade_avx2.cc).
#pragma once

#include <embree3/rtcore.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "render/renderer.h"
#include "store/scene_mesh.h"

namespace agnav::render {

// Decoded textures and a copy of the per-vertex shading data.
struct RenderScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  // Shading data laid out per triangle in 32 bytes (two to a cache line):
  // its texture coordinates as affine functions of the hit point P (world,
  // metres), u = u0 + grad_u . P and v = v0 + grad_v . P, the barycentric
  // interpolation of its corners' UVs extended over its plane (zero without
  // a texture). The gradients also give the pixel footprint the mip level is
  // taken from (FootprintRho2).
  struct alignas(32) Tri {
    float u0, v0;
    float grad_u[3], grad_v[3];  // UV units per metre, along the triangle's plane
  };
  static_assert(sizeof(Tri) == 32);
  // The triangles grouped by material, in the mesh's order within each: the
  // Embree geometry of material m (geomID m) holds material m's triangles,
  // so a hit's record is tris[first_tri[geomID] + primID] and its material
  // is its geomID, with no lookup of its own (a per-triangle material array
  // cost a cache miss a hit).
  std::vector<Tri> tris;
  std::vector<uint32_t> first_tri;  // by material: its first triangle in tris
  std::vector<uint8_t> tri_colors;  // 9 per triangle (in tris' order) or empty
  size_t triangles = 0;
  // 16 words, so the vector shader gathers everything about a material by
  // index: the untextured colour, texture, and that texture's level-0 size,
  // first texel, number of mip levels and how it wraps.
  struct alignas(64) Mat {
    float color[3];        // untextured: base colour or ambient (RenderOptions::untextured)
    int texture;           // -1 = none
    int tex_w, tex_h;      // 0 without a texture
    int tex_offset;        // first texel of the texture in `texels`
    int levels;            // mip levels (1 without a texture)
    int clamp_u, clamp_v;  // -1 (all bits set) where the axis clamps to the edge, else 0
    Sampler sampler;       // the portable shader's (wrap modes, filters)
    int pad[4];
  };
  static_assert(sizeof(Mat) == 64);
  // By rule: [0] base colour, [1] ambient colour (UntexturedRule order).
  std::vector<Mat> materials[2];
  // Every textured material samples trilinearly with repeat or clamp
  // wrapping: what the vector shader implements.
  bool vector_samplers = true;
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

// Filtering weighs texels in 1/256 steps, as GPU texture units do, and
// rounds (truncating would darken every filtered texel by up to one level),
// so the portable and the vector shader compute the same integers: per
// channel, lerp(a, b, f) = (a * (256 - f) + b * f + 128) >> 8 with f in
// [0, 256] the rounded weight, first along x in both rows, then along y, then
// between the two mip levels.
inline int Lerp8(int a, int b, int f) { return (a * (256 - f) + b * f + 128) >> 8; }

// The mip level of a hit in 1/256ths, by the GPU's rule (GL 4.6 §8.14.1):
// lambda = log2(rho), rho the longer of the pixel footprint's two axes in
// level-0 texels, from rho2 = rho^2 (renderer.cc FootprintRho2). log2 of
// rho2 is taken piecewise-linearly between powers of two, from the float's
// exponent and top 11 mantissa bits, as Mesa's llvmpipe takes it
// (lp_build_lod_selector: fast_log2 of rho^2, halved; within 0.045 of a
// level of the exact log2), in integers, so both shaders get the same value.
// Clamped to [0, (levels - 1) * 256]: 0 when magnified, the coarsest at
// grazing angles (an edge-on hit gives inf or NaN, whose bits clamp high).
inline int MipLevel256Unclamped(float rho2) {
  uint32_t bits;
  std::memcpy(&bits, &rho2, sizeof bits);
  const int log2_rho2 = static_cast<int>(bits >> 12) - 127 * 2048;  // in 1/2048ths
  return (log2_rho2 + 8) >> 4;  // log2(rho) = log2(rho^2) / 2, rounded to 1/256ths
}
inline int MipLevel256(float rho2, int levels) {
  return std::min(std::max(MipLevel256Unclamped(rho2), 0), (levels - 1) * 256);
}

// What a packet's shading needs beyond the scene and the hits: one view's.
struct ShadeParams {
  const RenderScene::Impl::Mat* materials = nullptr;  // by the renderer's untextured rule
  bool vertex_colors = false;  // untextured hits multiply the mesh's vertex colours
  bool headlight = false;
  bool cull_back_faces = false;  // the vector shader reports back-face hits
  float max_depth = 10;          // depth is clipped here, as Habitat's depth sensor clips it
  // The change of the ray direction from one pixel to the next, right and
  // down (MakePacket's; directions have z = -1 in the camera frame): the
  // rays of a hit's 2 x 2 quad, for its footprint.
  float ray_dx[3] = {0, 0, 0}, ray_dy[3] = {0, 0, 0};
  float ray_org[3] = {0, 0, 0};  // the camera: hit points are ray_org + t d
};

// How far a ray is traced: far enough for any house, so every surface the
// camera sees is drawn (a wall 28 m down a hall included); depth is then
// clipped to max_depth, and only a ray that meets nothing reads 0.
inline constexpr float kRayFar = 1.0e4f;

// Shades one 16-ray packet whose top-left pixel is (x0, row0) of the strip,
// with AVX2 gathers (8 lanes at a time). Packets start on even rows and
// columns, so their 2 x 2 pixel quads are the GPU's. Returns the lanes (bit
// i for lane i) whose hit is a back face when params.cull_back_faces (their
// pixels are to be traced and shaded again), else 0.
// REQUIRES: the CPU has AVX2 and FMA; the scene has no vertex colours.
int ShadePacketAvx2(const RenderScene::Impl& s, const ShadeParams& params, int x0, int row0,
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
