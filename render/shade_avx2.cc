// The AVX2 shader: the scalar shader's arithmetic (renderer.cc ShadePacket)
// eight lanes at a time, with gathers for triangle records, materials and
// texels. Compiled for AVX2+FMA via target attributes and chosen at run time.
#include <immintrin.h>

#include <algorithm>
#include <cstring>

#include "render/scene_impl.h"

namespace agnav::render {
namespace {

#define AVX2 __attribute__((target("avx2,fma")))

// floor(x) - n * floor(x / n) per lane, as an int in [0, n).
AVX2 inline __m256i WrapFloor(__m256 x, __m256 n, __m256i n_i) {
  __m256 q = _mm256_floor_ps(_mm256_div_ps(x, n));
  __m256 r = _mm256_floor_ps(_mm256_fnmadd_ps(q, n, x));
  __m256i i = _mm256_cvttps_epi32(r);
  // Rounding can leave r == n or -1 at the edges; clamp into the texture.
  i = _mm256_max_epi32(i, _mm256_setzero_si256());
  return _mm256_min_epi32(i, _mm256_sub_epi32(n_i, _mm256_set1_epi32(1)));
}

AVX2 inline __m256 Channel(__m256i texel, int shift) {
  return _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(texel, shift), _mm256_set1_epi32(0xff)));
}

// [0, 1] -> rounded 0..255.
AVX2 inline __m256i To8(__m256 c) {
  c = _mm256_min_ps(_mm256_max_ps(c, _mm256_setzero_ps()), _mm256_set1_ps(1.0f));
  return _mm256_cvttps_epi32(_mm256_fmadd_ps(c, _mm256_set1_ps(255.0f), _mm256_set1_ps(0.5f)));
}

AVX2 void Shade8(const RenderScene::Impl& s, bool headlight, bool stream, int lane0, int x0, int y0, int width,
                 const RTCRayHit16& rh, const int* valid, View* view) {
  const __m256i invalid_geom = _mm256_set1_epi32(static_cast<int>(RTC_INVALID_GEOMETRY_ID));
  __m256i geom = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(&rh.hit.geomID[lane0]));
  __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(&valid[lane0]));
  __m256i hit = _mm256_andnot_si256(_mm256_cmpeq_epi32(geom, invalid_geom), v);
  __m256 hitf = _mm256_castsi256_ps(hit);
  if (_mm256_testz_si256(hit, hit)) {  // all eight missed: zeros, nothing to gather
    for (int row = 0; row < 2; ++row) {
      int lane = lane0 + 4 * row;
      if (!valid[lane]) continue;
      size_t px = size_t(y0 + lane / kPacketW) * width + x0;
      int n = std::min(kPacketW, width - x0);
      std::memset(&view->depth[px], 0, sizeof(float) * n);
      std::memset(&view->rgb[3 * px], 0, 3 * n);
    }
    return;
  }
  __m256i prim = _mm256_and_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(&rh.hit.primID[lane0])), hit);

  // Triangle records: 8 floats each (uv[6], material, pad).
  const float* tris = reinterpret_cast<const float*>(s.tris.data());
  __m256i rec = _mm256_slli_epi32(prim, 3);
  __m256 uv[6];
  for (int k = 0; k < 6; ++k) {
    uv[k] = _mm256_mask_i32gather_ps(_mm256_setzero_ps(), tris, _mm256_add_epi32(rec, _mm256_set1_epi32(k)), hitf, 4);
  }
  __m256i mat = _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), reinterpret_cast<const int*>(tris),
                                            _mm256_add_epi32(rec, _mm256_set1_epi32(6)), hit, 4);
  // Materials: 8 words each (base r, g, b, texture, width, height, first texel, pad).
  const float* mats = reinterpret_cast<const float*>(s.materials.data());
  __m256i mrec = _mm256_slli_epi32(mat, 3);
  __m256 cr = _mm256_mask_i32gather_ps(_mm256_setzero_ps(), mats, mrec, hitf, 4);
  __m256 cg = _mm256_mask_i32gather_ps(_mm256_setzero_ps(), mats, _mm256_add_epi32(mrec, _mm256_set1_epi32(1)), hitf, 4);
  __m256 cb = _mm256_mask_i32gather_ps(_mm256_setzero_ps(), mats, _mm256_add_epi32(mrec, _mm256_set1_epi32(2)), hitf, 4);
  __m256i tex = _mm256_mask_i32gather_epi32(_mm256_set1_epi32(-1), reinterpret_cast<const int*>(mats),
                                            _mm256_add_epi32(mrec, _mm256_set1_epi32(3)), hit, 4);
  __m256i textured = _mm256_andnot_si256(_mm256_cmpeq_epi32(tex, _mm256_set1_epi32(-1)), hit);
  if (!_mm256_testz_si256(textured, textured)) {
    __m256 b1 = _mm256_loadu_ps(&rh.hit.u[lane0]), b2 = _mm256_loadu_ps(&rh.hit.v[lane0]);
    __m256 b0 = _mm256_sub_ps(_mm256_sub_ps(_mm256_set1_ps(1.0f), b1), b2);
    __m256 u = _mm256_fmadd_ps(b0, uv[0], _mm256_fmadd_ps(b1, uv[2], _mm256_mul_ps(b2, uv[4])));
    __m256 vv = _mm256_fmadd_ps(b0, uv[1], _mm256_fmadd_ps(b1, uv[3], _mm256_mul_ps(b2, uv[5])));
    const int* mat_words = reinterpret_cast<const int*>(mats);
    // Untextured lanes get a 1 x 1 texture so the arithmetic stays finite (their result is discarded).
    __m256i w_i = _mm256_mask_i32gather_epi32(_mm256_set1_epi32(1), mat_words, _mm256_add_epi32(mrec, _mm256_set1_epi32(4)), textured, 4);
    __m256i h_i = _mm256_mask_i32gather_epi32(_mm256_set1_epi32(1), mat_words, _mm256_add_epi32(mrec, _mm256_set1_epi32(5)), textured, 4);
    __m256i off = _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), mat_words, _mm256_add_epi32(mrec, _mm256_set1_epi32(6)), textured, 4);
    __m256 wf = _mm256_cvtepi32_ps(w_i), hf = _mm256_cvtepi32_ps(h_i);
    // OpenGL UVs: v = 0 is the bottom row; texel centres at +0.5.
    __m256 x = _mm256_fmsub_ps(u, wf, _mm256_set1_ps(0.5f));
    __m256 y = _mm256_fmsub_ps(_mm256_sub_ps(_mm256_set1_ps(1.0f), vv), hf, _mm256_set1_ps(0.5f));
    __m256 ax = _mm256_sub_ps(x, _mm256_floor_ps(x)), ay = _mm256_sub_ps(y, _mm256_floor_ps(y));
    __m256i x0i = WrapFloor(x, wf, w_i), y0i = WrapFloor(y, hf, h_i);
    __m256i one = _mm256_set1_epi32(1);
    __m256i x1i = _mm256_add_epi32(x0i, one), y1i = _mm256_add_epi32(y0i, one);
    x1i = _mm256_andnot_si256(_mm256_cmpeq_epi32(x1i, w_i), x1i);  // wrap w -> 0
    y1i = _mm256_andnot_si256(_mm256_cmpeq_epi32(y1i, h_i), y1i);
    __m256i r0 = _mm256_add_epi32(off, _mm256_mullo_epi32(y0i, w_i));
    __m256i r1 = _mm256_add_epi32(off, _mm256_mullo_epi32(y1i, w_i));
    const int* texels = reinterpret_cast<const int*>(s.texels.data());
    __m256i t00 = _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), texels, _mm256_add_epi32(r0, x0i), textured, 4);
    __m256i t10 = _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), texels, _mm256_add_epi32(r0, x1i), textured, 4);
    __m256i t01 = _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), texels, _mm256_add_epi32(r1, x0i), textured, 4);
    __m256i t11 = _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), texels, _mm256_add_epi32(r1, x1i), textured, 4);
    const __m256 k = _mm256_set1_ps(1.0f / 255.0f), onef = _mm256_set1_ps(1.0f);
    __m256 w00 = _mm256_mul_ps(_mm256_mul_ps(_mm256_sub_ps(onef, ax), _mm256_sub_ps(onef, ay)), k);
    __m256 w10 = _mm256_mul_ps(_mm256_mul_ps(ax, _mm256_sub_ps(onef, ay)), k);
    __m256 w01 = _mm256_mul_ps(_mm256_mul_ps(_mm256_sub_ps(onef, ax), ay), k);
    __m256 w11 = _mm256_mul_ps(_mm256_mul_ps(ax, ay), k);
    __m256 texturedf = _mm256_castsi256_ps(textured);
    __m256 c[3] = {cr, cg, cb};
    for (int ch = 0; ch < 3; ++ch) {
      int shift = 8 * ch;
      __m256 t = _mm256_fmadd_ps(w00, Channel(t00, shift),
                                 _mm256_fmadd_ps(w10, Channel(t10, shift),
                                                 _mm256_fmadd_ps(w01, Channel(t01, shift),
                                                                 _mm256_mul_ps(w11, Channel(t11, shift)))));
      c[ch] = _mm256_blendv_ps(c[ch], _mm256_mul_ps(c[ch], t), texturedf);
    }
    cr = c[0];
    cg = c[1];
    cb = c[2];
  }
  if (headlight) {
    __m256 nx = _mm256_loadu_ps(&rh.hit.Ng_x[lane0]), ny = _mm256_loadu_ps(&rh.hit.Ng_y[lane0]);
    __m256 nz = _mm256_loadu_ps(&rh.hit.Ng_z[lane0]);
    __m256 dx = _mm256_loadu_ps(&rh.ray.dir_x[lane0]), dy = _mm256_loadu_ps(&rh.ray.dir_y[lane0]);
    __m256 dz = _mm256_loadu_ps(&rh.ray.dir_z[lane0]);
    __m256 dot = _mm256_fmadd_ps(nx, dx, _mm256_fmadd_ps(ny, dy, _mm256_mul_ps(nz, dz)));
    __m256 nn = _mm256_fmadd_ps(nx, nx, _mm256_fmadd_ps(ny, ny, _mm256_mul_ps(nz, nz)));
    __m256 dd = _mm256_fmadd_ps(dx, dx, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dz, dz)));
    __m256 absdot = _mm256_andnot_ps(_mm256_set1_ps(-0.0f), dot);
    __m256 cosine = _mm256_div_ps(absdot, _mm256_sqrt_ps(_mm256_mul_ps(nn, dd)));
    __m256 shade = _mm256_fmadd_ps(_mm256_set1_ps(0.65f), cosine, _mm256_set1_ps(0.35f));
    cr = _mm256_mul_ps(cr, shade);
    cg = _mm256_mul_ps(cg, shade);
    cb = _mm256_mul_ps(cb, shade);
  }
  // Interleave to RGB bytes: pack r | g << 8 | b << 16 per lane.
  __m256i rgb = _mm256_or_si256(_mm256_and_si256(To8(cr), hit),
                                _mm256_or_si256(_mm256_slli_epi32(_mm256_and_si256(To8(cg), hit), 8),
                                                _mm256_slli_epi32(_mm256_and_si256(To8(cb), hit), 16)));
  alignas(32) uint32_t packed[8];
  alignas(32) float depth[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(packed), rgb);
  // dir has z = -1 in the camera frame: t is z-depth; 0 on a miss.
  _mm256_store_ps(depth, _mm256_and_ps(_mm256_loadu_ps(&rh.ray.tfar[lane0]), hitf));
  // Lanes 0-3 and 4-7 are two rows of four pixels.
  for (int row = 0; row < 2; ++row) {
    int lane = lane0 + 4 * row;
    int y = y0 + lane / kPacketW;
    if (!valid[lane]) continue;  // the row is below the image
    size_t px = size_t(y) * width + x0;
    int n = std::min(kPacketW, width - x0);
    float* dst = &view->depth[px];
    uint8_t* out = &view->rgb[3 * px];
    if (stream && n == kPacketW && (reinterpret_cast<uintptr_t>(dst) & 15) == 0) {
      // Full row: non-temporal stores keep the output from evicting the BVH.
      _mm_stream_ps(dst, _mm_load_ps(&depth[4 * row]));
      const uint32_t* p = &packed[4 * row];
      uint32_t w0 = p[0] | (p[1] << 24), w1 = (p[1] >> 8) | (p[2] << 16), w2 = (p[2] >> 16) | (p[3] << 8);
      _mm_stream_si32(reinterpret_cast<int*>(out), static_cast<int>(w0));
      _mm_stream_si32(reinterpret_cast<int*>(out + 4), static_cast<int>(w1));
      _mm_stream_si32(reinterpret_cast<int*>(out + 8), static_cast<int>(w2));
      continue;
    }
    std::memcpy(dst, &depth[4 * row], sizeof(float) * n);
    for (int i = 0; i < n; ++i) std::memcpy(out + 3 * i, &packed[4 * row + i], 3);
  }
}

}  // namespace

AVX2 void ShadePacketAvx2(const RenderScene::Impl& s, bool headlight, bool stream, int x0, int y0, int width,
                          const RTCRayHit16& rh, const int* valid, View* view) {
  Shade8(s, headlight, stream, 0, x0, y0, width, rh, valid, view);
  Shade8(s, headlight, stream, 8, x0, y0, width, rh, valid, view);
}

}  // namespace agnav::render
