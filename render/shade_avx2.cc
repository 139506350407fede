// The AVX2 shader: the portable shader's arithmetic (renderer.cc ShadePacket)
// eight lanes at a time, with gathers for triangle records, materials and
// texels. Compiled for AVX2+FMA via target attributes and chosen at run time.
#include <immintrin.h>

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

// Lerp8 on both 16-bit halves of every lane; f and g = 256 - f in both
// halves (a g + b f + 128 <= 65408 fits them).
AVX2 inline __m256i Lerp16(__m256i a, __m256i b, __m256i f, __m256i g) {
  const __m256i sum = _mm256_add_epi16(_mm256_mullo_epi16(a, g), _mm256_mullo_epi16(b, f));
  return _mm256_srli_epi16(_mm256_add_epi16(sum, _mm256_set1_epi16(128)), 8);
}

// RGBA8 texels split into (R, B) and (G, A) pairs of 16-bit halves.
AVX2 inline __m256i RedBlue(__m256i t) {
  return _mm256_and_si256(t, _mm256_set1_epi32(0x00FF00FF));
}
AVX2 inline __m256i GreenAlpha(__m256i t) {
  return _mm256_and_si256(_mm256_srli_epi32(t, 8), _mm256_set1_epi32(0x00FF00FF));
}

// Bilinear blend of four RGBA8 texels a lane with weights fx, fy in [0, 256]
// (scene_impl.h Lerp8: along x in both rows, then along y).
AVX2 inline __m256i Bilerp(__m256i t00, __m256i t10, __m256i t01, __m256i t11, __m256i fx,
                           __m256i fy) {
  const __m256i k256 = _mm256_set1_epi32(0x01000100);
  __m256i fx2 = _mm256_or_si256(fx, _mm256_slli_epi32(fx, 16)), gx2 = _mm256_sub_epi16(k256, fx2);
  __m256i fy2 = _mm256_or_si256(fy, _mm256_slli_epi32(fy, 16)), gy2 = _mm256_sub_epi16(k256, fy2);
  __m256i top_rb = Lerp16(RedBlue(t00), RedBlue(t10), fx2, gx2);
  __m256i top_ga = Lerp16(GreenAlpha(t00), GreenAlpha(t10), fx2, gx2);
  __m256i bottom_rb = Lerp16(RedBlue(t01), RedBlue(t11), fx2, gx2);
  __m256i bottom_ga = Lerp16(GreenAlpha(t01), GreenAlpha(t11), fx2, gx2);
  __m256i rb = Lerp16(top_rb, bottom_rb, fy2, gy2), ga = Lerp16(top_ga, bottom_ga, fy2, gy2);
  return _mm256_or_si256(rb, _mm256_slli_epi32(ga, 8));
}

// r[k] lane i = r[i] lane k. (Written out: arrays in loops get spilled.)
AVX2 inline void Transpose8(__m256 r[8]) {
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
  const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
  const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
  const __m256 u0 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 u1 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 u2 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 u3 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 u4 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 u5 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 u6 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 u7 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(3, 2, 3, 2));
  r[0] = _mm256_permute2f128_ps(u0, u4, 0x20);
  r[1] = _mm256_permute2f128_ps(u1, u5, 0x20);
  r[2] = _mm256_permute2f128_ps(u2, u6, 0x20);
  r[3] = _mm256_permute2f128_ps(u3, u7, 0x20);
  r[4] = _mm256_permute2f128_ps(u0, u4, 0x31);
  r[5] = _mm256_permute2f128_ps(u1, u5, 0x31);
  r[6] = _mm256_permute2f128_ps(u2, u6, 0x31);
  r[7] = _mm256_permute2f128_ps(u3, u7, 0x31);
}

// Per channel Lerp8(a, b, f) of RGBA8 lanes, f in [0, 256) a lane.
AVX2 inline __m256i Lerp4(__m256i a, __m256i b, __m256i f) {
  __m256i f2 = _mm256_or_si256(f, _mm256_slli_epi32(f, 16));
  __m256i g2 = _mm256_sub_epi16(_mm256_set1_epi32(0x01000100), f2);
  __m256i rb = Lerp16(RedBlue(a), RedBlue(b), f2, g2);
  __m256i ga = Lerp16(GreenAlpha(a), GreenAlpha(b), f2, g2);
  return _mm256_or_si256(rb, _mm256_slli_epi32(ga, 8));
}

// a . b per lane, unfused: (ax bx + ay by) + az bz, as the portable shader rounds it.
AVX2 inline __m256 Dot(__m256 ax, __m256 ay, __m256 az, __m256 bx, __m256 by, __m256 bz) {
  return _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(ax, bx), _mm256_mul_ps(ay, by)),
                       _mm256_mul_ps(az, bz));
}

// Texel index floor(x) and floor(x) + 1 of a level n texels wide, clamped
// to the edge (renderer.cc WrapIndex).
AVX2 inline void ClampPair(__m256 floor_x, __m256i n, __m256i* i0, __m256i* i1) {
  const __m256i zero = _mm256_setzero_si256(), top = _mm256_sub_epi32(n, _mm256_set1_epi32(1));
  // (Out-of-range floors convert to INT_MIN, which clamps to 0.)
  const __m256i i = _mm256_cvttps_epi32(floor_x);
  *i0 = _mm256_min_epi32(_mm256_max_epi32(i, zero), top);
  *i1 = _mm256_min_epi32(_mm256_max_epi32(_mm256_add_epi32(i, _mm256_set1_epi32(1)), zero), top);
}

// The texels at index[i] and index[i] + 1 of each lane of `mask` (zero
// elsewhere) into *left and *right, gathered as one 8-byte element a lane.
AVX2 inline void GatherPairs(const int* texels, __m256i index, __m256i mask, __m256i* left,
                             __m256i* right) {
  const __m256i zero = _mm256_setzero_si256();
  const long long* base = reinterpret_cast<const long long*>(texels);
  // Lanes 0-3 and 4-7, each pair (left, right) in one 64-bit element.
  const __m256i lo =
      _mm256_mask_i32gather_epi64(zero, base, _mm256_castsi256_si128(index),
                                  _mm256_cvtepi32_epi64(_mm256_castsi256_si128(mask)), 4);
  const __m256i hi =
      _mm256_mask_i32gather_epi64(zero, base, _mm256_extracti128_si256(index, 1),
                                  _mm256_cvtepi32_epi64(_mm256_extracti128_si256(mask, 1)), 4);
  // Even words are the left texels, odd the right: [0 1 4 5 | 2 3 6 7] by
  // the in-lane shuffle, then the 64-bit quarters back into lane order.
  const __m256 a = _mm256_castsi256_ps(lo), b = _mm256_castsi256_ps(hi);
  *left = _mm256_permute4x64_epi64(
      _mm256_castps_si256(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0))),
      _MM_SHUFFLE(3, 1, 2, 0));
  *right = _mm256_permute4x64_epi64(
      _mm256_castps_si256(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 3, 1))),
      _MM_SHUFFLE(3, 1, 2, 0));
}

// Bilinear lookup (renderer.cc SampleLevel) in the lanes of `mask`: texture
// `tex` (level-0 size w0 x h0) at mip level `level`, a lane each (every lane
// the texture whose 16 level offsets uniform_offsets points at, when not
// null: then no gather finds them), repeated
// or, in the lanes of clamp_u / clamp_v, clamped to the edge. pow2_shift >=
// 0 when every lane has the same power-of-two, repeated texture, of level-0
// width 2^pow2_shift: then wrapping is a mask.
AVX2 inline __m256i SampleLevel8(const RenderScene::Impl& s, __m256i tex,
                                 const int* uniform_offsets, __m256i level, __m256i w0, __m256i h0,
                                 int pow2_shift, __m256i clamp_u, __m256i clamp_v, __m256 u,
                                 __m256 vv, __m256i mask) {
  const __m256i one = _mm256_set1_epi32(1), zero = _mm256_setzero_si256();
  const __m256i w_i = _mm256_max_epi32(_mm256_srlv_epi32(w0, level), one);
  const __m256i h_i = _mm256_max_epi32(_mm256_srlv_epi32(h0, level), one);
  __m256i off;                       // the lanes' levels' first texels
  if (uniform_offsets != nullptr) {  // one texture: its 16 level offsets, permuted by level
    const __m256i lo = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(uniform_offsets));
    const __m256i hi = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(uniform_offsets + 8));
    off = _mm256_blendv_epi8(_mm256_permutevar8x32_epi32(lo, level),
                             _mm256_permutevar8x32_epi32(hi, level),
                             _mm256_cmpgt_epi32(level, _mm256_set1_epi32(7)));
  } else {
    off = _mm256_mask_i32gather_epi32(zero, s.level_offsets.data(),
                                      _mm256_add_epi32(_mm256_slli_epi32(tex, 4), level), mask,
                                      4);  // kMaxMipLevels = 16
  }
  __m256 wf = _mm256_cvtepi32_ps(w_i), hf = _mm256_cvtepi32_ps(h_i);
  // OpenGL UVs: v = 0 is the bottom row; texel centres at +0.5.
  __m256 x = _mm256_sub_ps(_mm256_mul_ps(u, wf), _mm256_set1_ps(0.5f));
  __m256 y = _mm256_sub_ps(_mm256_mul_ps(_mm256_sub_ps(_mm256_set1_ps(1.0f), vv), hf),
                           _mm256_set1_ps(0.5f));
  __m256 floor_x = _mm256_floor_ps(x), floor_y = _mm256_floor_ps(y);
  const __m256 k256 = _mm256_set1_ps(256.0f);
  const __m256 half = _mm256_set1_ps(0.5f);  // rounded weights, unfused as the portable shader
  __m256i fx =
      _mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(_mm256_sub_ps(x, floor_x), k256), half));
  __m256i fy =
      _mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(_mm256_sub_ps(y, floor_y), k256), half));
  __m256i x0i, x1i, r0, r1;
  if (pow2_shift >= 0) {
    // (Out-of-range floors convert to INT_MIN, which masks into the texture too.)
    const __m256i wmask = _mm256_sub_epi32(w_i, one), hmask = _mm256_sub_epi32(h_i, one);
    const __m256i shift =
        _mm256_max_epi32(_mm256_sub_epi32(_mm256_set1_epi32(pow2_shift), level), zero);
    __m256i ix = _mm256_cvttps_epi32(floor_x), iy = _mm256_cvttps_epi32(floor_y);
    x0i = _mm256_and_si256(ix, wmask);
    x1i = _mm256_and_si256(_mm256_add_epi32(ix, one), wmask);
    r0 = _mm256_add_epi32(off, _mm256_sllv_epi32(_mm256_and_si256(iy, hmask), shift));
    r1 = _mm256_add_epi32(
        off, _mm256_sllv_epi32(_mm256_and_si256(_mm256_add_epi32(iy, one), hmask), shift));
  } else {
    x0i = WrapFloor(x, wf, w_i);
    __m256i y0i = WrapFloor(y, hf, h_i);
    x1i = _mm256_add_epi32(x0i, one);
    __m256i y1i = _mm256_add_epi32(y0i, one);
    x1i = _mm256_andnot_si256(_mm256_cmpeq_epi32(x1i, w_i), x1i);  // wrap w -> 0
    y1i = _mm256_andnot_si256(_mm256_cmpeq_epi32(y1i, h_i), y1i);
    if (!_mm256_testz_si256(clamp_u, clamp_u)) {
      __m256i c0, c1;
      ClampPair(floor_x, w_i, &c0, &c1);
      x0i = _mm256_blendv_epi8(x0i, c0, clamp_u);
      x1i = _mm256_blendv_epi8(x1i, c1, clamp_u);
    }
    if (!_mm256_testz_si256(clamp_v, clamp_v)) {
      __m256i c0, c1;
      ClampPair(floor_y, h_i, &c0, &c1);
      y0i = _mm256_blendv_epi8(y0i, c0, clamp_v);
      y1i = _mm256_blendv_epi8(y1i, c1, clamp_v);
    }
    r0 = _mm256_add_epi32(off, _mm256_mullo_epi32(y0i, w_i));
    r1 = _mm256_add_epi32(off, _mm256_mullo_epi32(y1i, w_i));
  }
  const int* texels = reinterpret_cast<const int*>(s.texels.data());
  __m256i t00, t10, t01, t11;
  // Where every lane's right texel is the one after its left (no lane at a
  // wrapped or clamped edge), each row's pair is one 8-byte gather element:
  // half the elements (what a gather costs goes by its elements).
  const __m256i apart =
      _mm256_andnot_si256(_mm256_cmpeq_epi32(x1i, _mm256_add_epi32(x0i, one)), mask);
  if (_mm256_testz_si256(apart, apart)) {
    GatherPairs(texels, _mm256_add_epi32(r0, x0i), mask, &t00, &t10);
    GatherPairs(texels, _mm256_add_epi32(r1, x0i), mask, &t01, &t11);
  } else {
    t00 = _mm256_mask_i32gather_epi32(zero, texels, _mm256_add_epi32(r0, x0i), mask, 4);
    t10 = _mm256_mask_i32gather_epi32(zero, texels, _mm256_add_epi32(r0, x1i), mask, 4);
    t01 = _mm256_mask_i32gather_epi32(zero, texels, _mm256_add_epi32(r1, x0i), mask, 4);
    t11 = _mm256_mask_i32gather_epi32(zero, texels, _mm256_add_epi32(r1, x1i), mask, 4);
  }
  return Bilerp(t00, t10, t01, t11, fx, fy);
}

AVX2 inline __m256i Plus(__m256i a, int k) { return _mm256_add_epi32(a, _mm256_set1_epi32(k)); }

// Channel `shift / 8` of RGBA8 lanes as floats in [0, 1].
AVX2 inline __m256 Unit(__m256i texel, int shift) {
  __m256 c = _mm256_cvtepi32_ps(
      _mm256_and_si256(_mm256_srli_epi32(texel, shift), _mm256_set1_epi32(0xff)));
  return _mm256_mul_ps(c, _mm256_set1_ps(1.0f / 255.0f));
}

// [0, 1] -> rounded 0..255.
AVX2 inline __m256i To8(__m256 c) {
  c = _mm256_min_ps(_mm256_max_ps(c, _mm256_setzero_ps()), _mm256_set1_ps(1.0f));
  return _mm256_cvttps_epi32(_mm256_fmadd_ps(c, _mm256_set1_ps(255.0f), _mm256_set1_ps(0.5f)));
}

// Lanes 0-3 and 4-7 are two rows of four pixels, `stride` apart.
AVX2 inline void Store8(__m256i rgbx, __m256 depth, size_t stride, uint32_t* rgbx_out,
                        float* depth_out) {
  _mm_storeu_si128(reinterpret_cast<__m128i*>(rgbx_out), _mm256_castsi256_si128(rgbx));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(rgbx_out + stride),
                   _mm256_extracti128_si256(rgbx, 1));
  _mm_storeu_ps(depth_out, _mm256_castps256_ps128(depth));
  _mm_storeu_ps(depth_out + stride, _mm256_extractf128_ps(depth, 1));
}

// a b - c d, unfused.
AVX2 inline __m256 MulSub(__m256 a, __m256 b, __m256 c, __m256 d) {
  return _mm256_sub_ps(_mm256_mul_ps(a, b), _mm256_mul_ps(c, d));
}

// A hit's normal, ray and their dot product, eight lanes.
struct Normals8 {
  __m256 nx, ny, nz, dx, dy, dz, nd;
};

// x - ox a - oy b, unfused: (x - ox a) - oy b.
AVX2 inline __m256 Back(__m256 x, __m256 a, __m256 b, __m256 ox, __m256 oy) {
  return _mm256_sub_ps(_mm256_sub_ps(x, _mm256_mul_ps(ox, a)), _mm256_mul_ps(oy, b));
}

// renderer.cc FootprintRho2, eight lanes: grad[0..2] and grad[3..5] the
// lanes' grad_u and grad_v (tex_w, tex_h their textures' sizes), (ox, oy) their pixels' offsets in
// their 2 x 2 quads, t the z-depths, g their normals and rays. Unfused, in the same order.
AVX2 inline __m256 FootprintRho2(const ShadeParams& p, const __m256* grad, __m256 ox, __m256 oy,
                                 __m256 t, const Normals8& g, __m256 tex_w, __m256 tex_h) {
  __m256 rdx[3], rdy[3];
  for (int c = 0; c < 3; ++c) {
    rdx[c] = _mm256_set1_ps(p.ray_dx[c]);
    rdy[c] = _mm256_set1_ps(p.ray_dy[c]);
  }
  const __m256 ndx = Dot(g.nx, g.ny, g.nz, rdx[0], rdx[1], rdx[2]);
  const __m256 ndy = Dot(g.nx, g.ny, g.nz, rdy[0], rdy[1], rdy[2]);
  const __m256 ux = Dot(grad[0], grad[1], grad[2], rdx[0], rdx[1], rdx[2]);
  const __m256 uy = Dot(grad[0], grad[1], grad[2], rdy[0], rdy[1], rdy[2]);
  const __m256 vx = Dot(grad[3], grad[4], grad[5], rdx[0], rdx[1], rdx[2]);
  const __m256 vy = Dot(grad[3], grad[4], grad[5], rdy[0], rdy[1], rdy[2]);
  const __m256 nr = Back(g.nd, ndx, ndy, ox, oy);
  const __m256 u0 = Back(Dot(grad[0], grad[1], grad[2], g.dx, g.dy, g.dz), ux, uy, ox, oy);
  const __m256 v0 = Back(Dot(grad[3], grad[4], grad[5], g.dx, g.dy, g.dz), vx, vy, ox, oy);
  // In level-0 texels.
  const __m256 eux = _mm256_mul_ps(MulSub(ux, nr, u0, ndx), tex_w);
  const __m256 evx = _mm256_mul_ps(MulSub(vx, nr, v0, ndx), tex_h);
  const __m256 euy = _mm256_mul_ps(MulSub(uy, nr, u0, ndy), tex_w);
  const __m256 evy = _mm256_mul_ps(MulSub(vy, nr, v0, ndy), tex_h);
  const __m256 along_x = _mm256_add_ps(_mm256_mul_ps(eux, eux), _mm256_mul_ps(evx, evx));
  const __m256 along_y = _mm256_add_ps(_mm256_mul_ps(euy, euy), _mm256_mul_ps(evy, evy));
  const __m256 den_x = _mm256_mul_ps(nr, _mm256_add_ps(nr, ndx));
  const __m256 den_y = _mm256_mul_ps(nr, _mm256_add_ps(nr, ndy));
  const __m256 sq_x = _mm256_mul_ps(den_x, den_x), sq_y = _mm256_mul_ps(den_y, den_y);
  const __m256 x_longer =
      _mm256_cmp_ps(_mm256_mul_ps(along_x, sq_y), _mm256_mul_ps(along_y, sq_x), _CMP_GT_OQ);
  const __m256 k = _mm256_mul_ps(t, g.nd);
  return _mm256_mul_ps(_mm256_mul_ps(k, k),
                       _mm256_div_ps(_mm256_blendv_ps(along_y, along_x, x_longer),
                                     _mm256_blendv_ps(sq_y, sq_x, x_longer)));
}

// scene_impl.h MipLevel256Unclamped, eight lanes.
AVX2 inline __m256i MipLevel256x8(__m256 rho2) {
  const __m256i log2_rho2 = _mm256_sub_epi32(_mm256_srli_epi32(_mm256_castps_si256(rho2), 12),
                                             _mm256_set1_epi32(127 * 2048));
  return _mm256_srai_epi32(_mm256_add_epi32(log2_rho2, _mm256_set1_epi32(8)), 4);
}

// The materials of eight lanes (scene_impl.h Mat: colour r, g, b, texture,
// width, height, first texel, levels, clamp_u, clamp_v, ...), one per lane
// of `mat` where `hit`. Neighbouring pixels mostly share one: then its
// record is read once and broadcast instead of gathered field by field.
struct MatLanes {
  const RenderScene::Impl::Mat* first;  // the first hit lane's
  bool uniform;                         // every hit lane has `first`
  __m256 cr, cg, cb;
  __m256i textured;  // hit lanes with a texture
  __m256i w, h, tex, levels, clamp_u, clamp_v;
};

AVX2 inline MatLanes LoadMaterials(const RenderScene::Impl::Mat* mats, __m256i mat, __m256i hit,
                                   int hit_bits) {
  MatLanes l;
  alignas(32) int mat_lanes[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(mat_lanes), mat);
  const int first_mat = mat_lanes[__builtin_ctz(static_cast<unsigned>(hit_bits))];
  const __m256i same = _mm256_cmpeq_epi32(mat, _mm256_set1_epi32(first_mat));
  l.uniform = (_mm256_movemask_ps(_mm256_castsi256_ps(same)) | ~hit_bits | ~0xff) == -1;
  l.first = &mats[first_mat];
  const RenderScene::Impl::Mat& m = *l.first;
  if (l.uniform) {
    l.cr = _mm256_set1_ps(m.color[0]);
    l.cg = _mm256_set1_ps(m.color[1]);
    l.cb = _mm256_set1_ps(m.color[2]);
    l.textured = m.texture >= 0 ? hit : _mm256_setzero_si256();
    l.w = _mm256_set1_epi32(m.texture >= 0 ? m.tex_w : 1);
    l.h = _mm256_set1_epi32(m.texture >= 0 ? m.tex_h : 1);
    l.tex = _mm256_set1_epi32(m.texture);
    l.levels = _mm256_set1_epi32(m.levels);
    l.clamp_u = _mm256_set1_epi32(m.clamp_u);
    l.clamp_v = _mm256_set1_epi32(m.clamp_v);
    return l;
  }
  const float* words = reinterpret_cast<const float*>(mats);
  const int* int_words = reinterpret_cast<const int*>(mats);
  const __m256i mrec = _mm256_slli_epi32(mat, 4);
  const __m256 hitf = _mm256_castsi256_ps(hit);
  l.cr = _mm256_mask_i32gather_ps(_mm256_setzero_ps(), words, mrec, hitf, 4);
  l.cg = _mm256_mask_i32gather_ps(_mm256_setzero_ps(), words, Plus(mrec, 1), hitf, 4);
  l.cb = _mm256_mask_i32gather_ps(_mm256_setzero_ps(), words, Plus(mrec, 2), hitf, 4);
  l.tex = _mm256_mask_i32gather_epi32(_mm256_set1_epi32(-1), int_words, Plus(mrec, 3), hit, 4);
  l.textured = _mm256_andnot_si256(_mm256_cmpeq_epi32(l.tex, _mm256_set1_epi32(-1)), hit);
  // Untextured lanes get a 1 x 1 texture so the arithmetic stays finite
  // (their result is discarded).
  const __m256i one = _mm256_set1_epi32(1), zero = _mm256_setzero_si256();
  l.w = _mm256_mask_i32gather_epi32(one, int_words, Plus(mrec, 4), l.textured, 4);
  l.h = _mm256_mask_i32gather_epi32(one, int_words, Plus(mrec, 5), l.textured, 4);
  l.levels = _mm256_mask_i32gather_epi32(one, int_words, Plus(mrec, 7), l.textured, 4);
  l.clamp_u = _mm256_mask_i32gather_epi32(zero, int_words, Plus(mrec, 8), l.textured, 4);
  l.clamp_v = _mm256_mask_i32gather_epi32(zero, int_words, Plus(mrec, 9), l.textured, 4);
  return l;
}

// The trilinear texel of each textured lane of `ml` (renderer.cc Sample):
// the mip level from the footprint (FootprintRho2, MipLevel256x8), then
// one or two levels sampled. rec[0..7] are the lanes' triangle records
// (scene_impl.h Tri: u0, v0, grad_u, grad_v).
AVX2 inline __m256i Texture8(const RenderScene::Impl& s, const ShadeParams& params,
                             const MatLanes& ml, const __m256* rec, const RTCRayHit16& rh,
                             int lane0, const Normals8& g) {
  const __m256* grad = rec + 2;  // grad_u[3], grad_v[3]
  const __m256 t = _mm256_loadu_ps(&rh.ray.tfar[lane0]);
  // The hit point, then its UVs from the triangle's affine map (unfused, in
  // the portable shader's order).
  const __m256 px = _mm256_add_ps(_mm256_set1_ps(params.ray_org[0]), _mm256_mul_ps(t, g.dx));
  const __m256 py = _mm256_add_ps(_mm256_set1_ps(params.ray_org[1]), _mm256_mul_ps(t, g.dy));
  const __m256 pz = _mm256_add_ps(_mm256_set1_ps(params.ray_org[2]), _mm256_mul_ps(t, g.dz));
  const __m256 u = _mm256_add_ps(rec[0], Dot(grad[0], grad[1], grad[2], px, py, pz));
  const __m256 vv = _mm256_add_ps(rec[1], Dot(grad[3], grad[4], grad[5], px, py, pz));
  // Lanes 0-3 and 4-7 are the two rows of a row of 2 x 2 quads.
  const __m256 ox = _mm256_setr_ps(0, 1, 0, 1, 0, 1, 0, 1);
  const __m256 oy = _mm256_setr_ps(0, 0, 0, 0, 1, 1, 1, 1);
  const __m256 rho2 =
      FootprintRho2(params, grad, ox, oy, t, g, _mm256_cvtepi32_ps(ml.w), _mm256_cvtepi32_ps(ml.h));
  const __m256i one = _mm256_set1_epi32(1);
  const __m256i top = _mm256_sub_epi32(ml.levels, one);
  const __m256i l256 = _mm256_min_epi32(
      _mm256_max_epi32(MipLevel256x8(rho2), _mm256_setzero_si256()), _mm256_slli_epi32(top, 8));
  const __m256i level = _mm256_srai_epi32(l256, 8);
  const __m256i frac = _mm256_and_si256(l256, _mm256_set1_epi32(255));
  const RenderScene::Impl::Mat& m = *ml.first;
  const RenderScene::Impl::Tex* tx =
      ml.uniform && m.texture >= 0 ? &s.textures[m.texture] : nullptr;
  const int pow2_shift = tx != nullptr && tx->level[0].wshift >= 0 && tx->level[0].hmask >= 0 &&
                                 m.clamp_u == 0 && m.clamp_v == 0
                             ? tx->level[0].wshift
                             : -1;
  const int* offsets = tx != nullptr
                           ? &s.level_offsets[size_t(m.texture) * RenderScene::Impl::kMaxMipLevels]
                           : nullptr;
  __m256i texel = SampleLevel8(s, ml.tex, offsets, level, ml.w, ml.h, pow2_shift, ml.clamp_u,
                               ml.clamp_v, u, vv, ml.textured);
  const __m256i blend =
      _mm256_and_si256(ml.textured, _mm256_cmpgt_epi32(frac, _mm256_setzero_si256()));
  if (!_mm256_testz_si256(blend, blend)) {  // trilinear: lanes between two levels
    __m256i next =
        SampleLevel8(s, ml.tex, offsets, _mm256_min_epi32(_mm256_add_epi32(level, one), top), ml.w,
                     ml.h, pow2_shift, ml.clamp_u, ml.clamp_v, u, vv, blend);
    texel = Lerp4(texel, next, frac);
  }
  return texel;
}

AVX2 int Shade8(const RenderScene::Impl& s, const ShadeParams& params, int lane0, int x0, int row0,
                const RTCRayHit16& rh, const int* valid, StripBuffer* strip) {
  const size_t stride = strip->stride, px = (row0 + lane0 / kPacketW) * stride + x0;
  uint32_t* rgbx_out = &strip->rgbx[px];
  float* depth_out = &strip->depth[px];
  const __m256i invalid_geom = _mm256_set1_epi32(static_cast<int>(RTC_INVALID_GEOMETRY_ID));
  __m256i geom = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(&rh.hit.geomID[lane0]));
  __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(&valid[lane0]));
  __m256i hit = _mm256_andnot_si256(_mm256_cmpeq_epi32(geom, invalid_geom), v);
  __m256 hitf = _mm256_castsi256_ps(hit);
  const int hit_bits = _mm256_movemask_ps(hitf);
  if (hit_bits == 0) {  // all eight missed: zeros, nothing to gather
    Store8(_mm256_setzero_si256(), _mm256_setzero_ps(), stride, rgbx_out, depth_out);
    return 0;
  }
  __m256i prim = _mm256_and_si256(
      _mm256_loadu_si256(reinterpret_cast<const __m256i*>(&rh.hit.primID[lane0])), hit);
  // The geometry is the material (scene_impl.h tris); 0 on missed lanes.
  const __m256i mat = _mm256_and_si256(geom, hit);

  // Triangle records: 8 words each (u0, v0, grad_u[3], grad_v[3]), loaded
  // whole and transposed (cheaper than gathers): rec[k] holds word k of
  // every lane's record. Missed lanes read material 0's first record, which
  // nothing below uses.
  const float* tris = reinterpret_cast<const float*>(s.tris.data());
  alignas(32) int prims[8], mats[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(prims), prim);
  _mm256_store_si256(reinterpret_cast<__m256i*>(mats), mat);
  const uint32_t* first = s.first_tri.data();
  __m256 rec[8];
  for (int i = 0; i < 8; ++i)
    rec[i] = _mm256_load_ps(tris + 8 * (size_t(first[mats[i]]) + uint32_t(prims[i])));
  Transpose8(rec);

  const MatLanes ml = LoadMaterials(params.materials, mat, hit, hit_bits);
  const RenderScene::Impl::Mat& m = *ml.first;
  const bool uniform = ml.uniform;
  __m256 cr = ml.cr, cg = ml.cg, cb = ml.cb;
  const __m256i textured = ml.textured;

  // The hit's geometry, unfused and in the portable shader's order: the mip
  // level and the headlight use it.
  __m256 nx = _mm256_setzero_ps(), ny = nx, nz = nx, dx = nx, dy = nx, dz = nx, nd = nx;
  const bool any_textured = !_mm256_testz_si256(textured, textured);
  if (any_textured || params.headlight || params.cull_back_faces) {
    nx = _mm256_loadu_ps(&rh.hit.Ng_x[lane0]);
    ny = _mm256_loadu_ps(&rh.hit.Ng_y[lane0]);
    nz = _mm256_loadu_ps(&rh.hit.Ng_z[lane0]);
    dx = _mm256_loadu_ps(&rh.ray.dir_x[lane0]);
    dy = _mm256_loadu_ps(&rh.ray.dir_y[lane0]);
    dz = _mm256_loadu_ps(&rh.ray.dir_z[lane0]);
    nd = Dot(nx, ny, nz, dx, dy, dz);
  }

  const __m256i texel =  // RGBA8 of the textured lanes
      any_textured ? Texture8(s, params, ml, rec, rh, lane0, {nx, ny, nz, dx, dy, dz, nd})
                   : _mm256_setzero_si256();

  __m256i rgbx;
  if (uniform && m.texture >= 0 && !params.headlight) {
    // Textured, no light: the colour is the texel (white x texture; the
    // general formula below gives the same bytes).
    rgbx = _mm256_and_si256(texel, _mm256_and_si256(hit, _mm256_set1_epi32(0x00FFFFFF)));
  } else {
    __m256 texturedf = _mm256_castsi256_ps(textured);
    cr = _mm256_blendv_ps(cr, Unit(texel, 0), texturedf);
    cg = _mm256_blendv_ps(cg, Unit(texel, 8), texturedf);
    cb = _mm256_blendv_ps(cb, Unit(texel, 16), texturedf);
    if (params.headlight) {
      const __m256 nn = Dot(nx, ny, nz, nx, ny, nz), dd = Dot(dx, dy, dz, dx, dy, dz);
      __m256 absdot = _mm256_andnot_ps(_mm256_set1_ps(-0.0f), nd);
      __m256 cosine = _mm256_div_ps(absdot, _mm256_sqrt_ps(_mm256_mul_ps(nn, dd)));
      __m256 shade = _mm256_fmadd_ps(_mm256_set1_ps(0.65f), cosine, _mm256_set1_ps(0.35f));
      cr = _mm256_mul_ps(cr, shade);
      cg = _mm256_mul_ps(cg, shade);
      cb = _mm256_mul_ps(cb, shade);
    }
    rgbx =
        _mm256_and_si256(_mm256_or_si256(To8(cr), _mm256_or_si256(_mm256_slli_epi32(To8(cg), 8),
                                                                  _mm256_slli_epi32(To8(cb), 16))),
                         hit);
  }
  // dir has z = -1 in the camera frame: t is z-depth, clipped at max_depth; 0 on a miss.
  __m256 depth = _mm256_and_ps(
      _mm256_min_ps(_mm256_loadu_ps(&rh.ray.tfar[lane0]), _mm256_set1_ps(params.max_depth)), hitf);
  Store8(rgbx, depth, stride, rgbx_out, depth_out);
  if (!params.cull_back_faces) return 0;
  // Back faces: Ng . dir not < 0 (NaN included), on hit lanes.
  const __m256 back = _mm256_andnot_ps(_mm256_cmp_ps(nd, _mm256_setzero_ps(), _CMP_LT_OQ), hitf);
  return _mm256_movemask_ps(back);
}

}  // namespace

AVX2 int ShadePacketAvx2(const RenderScene::Impl& s, const ShadeParams& params, int x0, int row0,
                         const RTCRayHit16& rh, const int* valid, StripBuffer* strip) {
  const int top = Shade8(s, params, 0, x0, row0, rh, valid, strip);
  return top | Shade8(s, params, 8, x0, row0, rh, valid, strip) << 8;
}

AVX2 void PackRgbAvx2(const uint32_t* rgbx, int n, uint8_t* rgb) {
  // Per 128-bit half: four RGBX pixels -> twelve RGB bytes (then four spare).
  const __m256i pick = _mm256_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1, 0,
                                        1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1);
  int i = 0;
  // Each step writes 28 bytes for 24: stop while the spare 4 still land inside rgb.
  for (; i + 10 <= n; i += 8) {
    __m256i p =
        _mm256_shuffle_epi8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(rgbx + i)), pick);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(rgb + 3 * i), _mm256_castsi256_si128(p));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(rgb + 3 * i + 12), _mm256_extracti128_si256(p, 1));
  }
  PackRgb(rgbx + i, n - i, rgb + 3 * i);
}

}  // namespace agnav::render
