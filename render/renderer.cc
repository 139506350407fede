#include "render/renderer.h"

#include "render/scene_impl.h"

#include <embree3/rtcore.h>
#include <emmintrin.h>
#include <pmmintrin.h>
#include <stb/stb_image.h>
#include <xmmintrin.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <functional>

namespace agnav::render {

namespace {

constexpr int kTile = kStripRows;  // tiles of 8 x 8 pixels, traced as four 4 x 4 packets

void SetFloatModes() {
  // Denormals slow traversal down; Embree asks for FTZ/DAZ in every thread.
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

// floor() without a libm call (the x86-64 baseline has no roundss);
// REQUIRES: |x| < 2^31.
inline int FastFloor(float x) {
  int i = static_cast<int>(x);
  return i - (x < static_cast<float>(i));
}

// Texel index i of a level n texels wide, wrapped as `wrap` says (GL 4.6
// §8.14.2); `mask` is n - 1 for power-of-two sizes, else -1.
inline int WrapIndex(int i, int n, int mask, TextureWrap wrap) {
  switch (wrap) {
    case TextureWrap::kRepeat:
      if (mask >= 0) return i & mask;
      i %= n;
      return i < 0 ? i + n : i;
    case TextureWrap::kClampToEdge:
      return std::min(std::max(i, 0), n - 1);
    case TextureWrap::kMirroredRepeat: {
      int m = i % (2 * n);
      if (m < 0) m += 2 * n;
      return m < n ? m : 2 * n - 1 - m;
    }
  }
  return 0;
}

// A lookup in one mip level, bilinear or nearest, wrapped as the sampler
// says; returns RGBA8 packed as r | g << 8 | b << 16 | a << 24 (weights as
// in scene_impl.h Lerp8).
inline uint32_t SampleLevel(const uint8_t* texels, const RenderScene::Impl::Level& t,
                            const Sampler& sampler, TextureFilter filter, float u, float v) {
  // Pack UVs follow OpenGL: v = 0 is the bottom row. Texel centres at +0.5.
  float x = u * t.w, y = (1.0f - v) * t.h;
  // Texture coordinates of real scenes stay far inside int range; clamp
  // pathological ones so FastFloor's contract holds.
  x = std::min(std::max(x, -1e9f), 1e9f);
  y = std::min(std::max(y, -1e9f), 1e9f);
  if (filter == TextureFilter::kNearest) {
    const int xi = WrapIndex(FastFloor(x), t.w, t.wmask, sampler.wrap_u);
    const int yi = WrapIndex(FastFloor(y), t.h, t.hmask, sampler.wrap_v);
    uint32_t out;
    std::memcpy(&out, texels + 4 * (t.offset + size_t(yi) * t.w + xi), 4);
    return out;
  }
  x -= 0.5f;
  y -= 0.5f;
  int ix = FastFloor(x), iy = FastFloor(y);
  int fx = static_cast<int>((x - static_cast<float>(ix)) * 256.0f + 0.5f);
  int fy = static_cast<int>((y - static_cast<float>(iy)) * 256.0f + 0.5f);
  int x0 = WrapIndex(ix, t.w, t.wmask, sampler.wrap_u);
  int x1 = WrapIndex(ix + 1, t.w, t.wmask, sampler.wrap_u);
  int y0 = WrapIndex(iy, t.h, t.hmask, sampler.wrap_v);
  int y1 = WrapIndex(iy + 1, t.h, t.hmask, sampler.wrap_v);
  const uint8_t* row0 = texels + 4 * (t.offset + size_t(y0) * t.w);
  const uint8_t* row1 = texels + 4 * (t.offset + size_t(y1) * t.w);
  uint32_t out = 0;
  for (int c = 0; c < 4; ++c) {
    int top = Lerp8(row0[4 * x0 + c], row0[4 * x1 + c], fx);
    int bottom = Lerp8(row1[4 * x0 + c], row1[4 * x1 + c], fx);
    out |= static_cast<uint32_t>(Lerp8(top, bottom, fy)) << (8 * c);
  }
  return out;
}

// The texture lookup at mip level l256 / 256 (scene_impl.h MipLevel256) as
// the sampler says: magnified (level 0) with its mag filter, else its min
// filter in the level the mip filter picks, or between the two levels.
inline uint32_t Sample(const uint8_t* texels, const RenderScene::Impl::Tex& t,
                       const Sampler& sampler, int l256, float u, float v) {
  if (l256 == 0) return SampleLevel(texels, t.level[0], sampler, sampler.mag, u, v);
  switch (sampler.mip) {
    case MipFilter::kNone:
      return SampleLevel(texels, t.level[0], sampler, sampler.min, u, v);
    case MipFilter::kNearest:  // the level nearest lambda, halves down (GL 4.6 (8.9))
      return SampleLevel(texels, t.level[(l256 + 127) >> 8], sampler, sampler.min, u, v);
    case MipFilter::kLinear:
      break;
  }
  const int level = l256 >> 8, frac = l256 & 255;
  uint32_t a = SampleLevel(texels, t.level[level], sampler, sampler.min, u, v);
  if (frac == 0) return a;
  uint32_t b =
      SampleLevel(texels, t.level[std::min(level + 1, t.levels - 1)], sampler, sampler.min, u, v);
  uint32_t out = 0;
  for (int c = 0; c < 32; c += 8) {
    out |= static_cast<uint32_t>(Lerp8((a >> c) & 0xff, (b >> c) & 0xff, frac)) << c;
  }
  return out;
}

// Appends the mip levels below level 0 of `t` (already in `texels`): each
// texel the rounded mean of the 2 x 2 texels above it, clamped at odd edges.
void BuildMipLevels(RenderScene::Impl::Tex* t, std::vector<uint8_t>* texels) {
  using Level = RenderScene::Impl::Level;
  while (t->levels < RenderScene::Impl::kMaxMipLevels) {
    const Level& up = t->level[t->levels - 1];
    if (up.w == 1 && up.h == 1) break;
    Level l;
    l.w = std::max(1, up.w >> 1);
    l.h = std::max(1, up.h >> 1);
    l.wmask = up.wmask >= 0 ? l.w - 1 : -1;
    l.hmask = up.hmask >= 0 ? l.h - 1 : -1;
    l.wshift = l.wmask >= 0 ? __builtin_ctz(static_cast<unsigned>(l.w)) : -1;
    l.offset = texels->size() / 4;
    texels->resize(texels->size() + size_t(l.w) * l.h * 4);
    const uint8_t* src = texels->data() + 4 * up.offset;
    uint8_t* dst = texels->data() + 4 * l.offset;
    for (int y = 0; y < l.h; ++y) {
      const int y0 = std::min(2 * y, up.h - 1), y1 = std::min(2 * y + 1, up.h - 1);
      for (int x = 0; x < l.w; ++x) {
        const int x0 = std::min(2 * x, up.w - 1), x1 = std::min(2 * x + 1, up.w - 1);
        for (int c = 0; c < 4; ++c) {
          int sum = src[4 * (size_t(y0) * up.w + x0) + c] + src[4 * (size_t(y0) * up.w + x1) + c] +
                    src[4 * (size_t(y1) * up.w + x0) + c] + src[4 * (size_t(y1) * up.w + x1) + c];
          dst[4 * (size_t(y) * l.w + x) + c] = static_cast<uint8_t>((sum + 2) >> 2);
        }
      }
    }
    t->level[t->levels++] = l;
  }
}

// Triangle t's texture coordinates as affine functions of the point on its
// plane (scene_impl.h Tri): the gradients of u and v along the plane, and
// u0, v0 so that u = u0 + grad_u . P. Zero when the triangle has no area.
RenderScene::Impl::Tri AffineUvs(const SceneMesh& m, size_t t) {
  const uint32_t* i = &m.indices[3 * t];
  auto corner = [&](int k) {
    return Vec3(m.positions[3 * i[k]], m.positions[3 * i[k] + 1], m.positions[3 * i[k] + 2]);
  };
  const Vec3 p0 = corner(0), e[2] = {corner(1) - p0, corner(2) - p0};
  double du[2], dv[2];
  for (int k = 0; k < 2; ++k) {
    du[k] = m.uvs[2 * i[k + 1]] - m.uvs[2 * i[0]];
    dv[k] = m.uvs[2 * i[k + 1] + 1] - m.uvs[2 * i[0] + 1];
  }
  // g = a e0 + b e1 with g . e_k = d_k: the Gram system of the two edges.
  const double g00 = e[0].dot(e[0]), g01 = e[0].dot(e[1]), g11 = e[1].dot(e[1]);
  const double det = g00 * g11 - g01 * g01;
  Vec3 gu = Vec3::Zero(), gv = Vec3::Zero();
  if (det > 1e-18 * g00 * g11 && det > 0) {
    gu = ((g11 * du[0] - g01 * du[1]) * e[0] + (g00 * du[1] - g01 * du[0]) * e[1]) / det;
    gv = ((g11 * dv[0] - g01 * dv[1]) * e[0] + (g00 * dv[1] - g01 * dv[0]) * e[1]) / det;
  }
  RenderScene::Impl::Tri tri{};
  tri.u0 = static_cast<float>(m.uvs[2 * i[0]] - gu.dot(p0));
  tri.v0 = static_cast<float>(m.uvs[2 * i[0] + 1] - gv.dot(p0));
  for (int c = 0; c < 3; ++c) {
    tri.grad_u[c] = static_cast<float>(gu[c]);
    tri.grad_v[c] = static_cast<float>(gv[c]);
  }
  return tri;
}

struct TileJob {
  int view, ty;  // view index, strip of 8 pixel rows
};

// The rays of one view: direction of pixel (x, y) = forward + x * dx + y * dy.
struct ViewRays {
  float org[3];
  float base[3];  // direction through the centre of pixel (0, 0)
  float dx[3];    // change per pixel to the right
  float dy[3];    // change per pixel down
};

ViewRays MakeViewRays(const Rig& rig, const Pose& pose, int k) {
  const PinholeCamera& cam = rig.camera;
  Vec3 o = rig.CameraWorld(pose);
  double yaw = pose.yaw + rig.ViewYaw(k);
  // Camera frame: right (1,0,0), up (0,1,0), forward (0,0,-1), rotated about +y.
  Vec3 right = RotateY({1, 0, 0}, yaw), fwd = RotateY({0, 0, -1}, yaw);
  double sx = 2 * cam.TanHalfH() / cam.width, sy = 2 * cam.TanHalfV() / cam.height;
  ViewRays v;
  for (int i = 0; i < 3; ++i) {
    double up = i == 1 ? 1.0 : 0.0;
    v.org[i] = static_cast<float>(o[i]);
    v.dx[i] = static_cast<float>(right[i] * sx);
    v.dy[i] = static_cast<float>(-up * sy);
    v.base[i] = static_cast<float>(fwd[i] + right[i] * (0.5 * sx - cam.TanHalfH()) +
                                   up * (cam.TanHalfV() - 0.5 * sy));
  }
  return v;
}

// Fills a 16-ray packet with the rays of pixels (x0 .. x0+3, y0 .. y0+3).
inline void MakePacket(const ViewRays& v, int width, int height, int x0, int y0, float far,
                       RTCRayHit16* rh, int valid[16]) {
  for (int i = 0; i < 16; ++i) {
    int x = x0 + i % kPacketW, y = y0 + i / kPacketW;
    valid[i] = (x < width && y < height) ? -1 : 0;
    float fx = static_cast<float>(x), fy = static_cast<float>(y);
    rh->ray.org_x[i] = v.org[0];
    rh->ray.org_y[i] = v.org[1];
    rh->ray.org_z[i] = v.org[2];
    rh->ray.dir_x[i] = v.base[0] + fx * v.dx[0] + fy * v.dy[0];
    rh->ray.dir_y[i] = v.base[1] + fx * v.dx[1] + fy * v.dy[1];
    rh->ray.dir_z[i] = v.base[2] + fx * v.dx[2] + fy * v.dy[2];
    rh->ray.tnear[i] = 0.0f;
    rh->ray.tfar[i] = far;
    rh->ray.time[i] = 0.0f;
    rh->ray.mask[i] = 0xFFFFFFFFu;  // Debian's Embree is built with ray masks on
    rh->ray.id[i] = 0;
    rh->ray.flags[i] = 0;
    rh->hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    rh->hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
}

// The intersect filter of a query that culls back faces, as habitat-sim's
// renderer does (GL face culling, counter-clockwise front faces): a hit on a
// triangle's back (its counter-clockwise normal, Embree's Ng, facing along
// the ray) or edge-on is not a hit, and the ray goes on.
void CullBackFaces(const RTCFilterFunctionNArguments* args) {
  const unsigned n = args->N;
  for (unsigned i = 0; i < n; ++i) {
    if (args->valid[i] != -1) continue;
    const float nd = RTCHitN_Ng_x(args->hit, n, i) * RTCRayN_dir_x(args->ray, n, i) +
                     RTCHitN_Ng_y(args->hit, n, i) * RTCRayN_dir_y(args->ray, n, i) +
                     RTCHitN_Ng_z(args->hit, n, i) * RTCRayN_dir_z(args->ray, n, i);
    if (!(nd < 0)) args->valid[i] = 0;
  }
}

// Traces the lanes of `back` (-1 each) again with back faces culled
// (CullBackFaces): lanes whose nearest hit was a back face. The nearest hit
// of all, when it is a front face, is the nearest front face, so a packet
// traced without a filter and then only these lanes again is what culling
// gives, at nearly the cost of tracing it as it is (filtering every
// candidate hit cost a quarter of the traversal).
void RetraceCulled(const int* back, RTCScene scene, RTCIntersectContext* culled, float far,
                   RTCRayHit16* rh) {
  for (int i = 0; i < 16; ++i) {
    if (!back[i]) continue;
    rh->ray.tfar[i] = far;
    rh->hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
  }
  rtcIntersect16(back, scene, culled, rh);
}

// The lanes of a traced packet whose hit is a back face (Ng . dir not < 0,
// NaN included) as -1 in back[16]; returns whether there is one.
bool BackLanes(const RTCRayHit16& rh, const int* valid, int back[16]) {
  __m128 any = _mm_setzero_ps();
  const __m128i invalid = _mm_set1_epi32(static_cast<int>(RTC_INVALID_GEOMETRY_ID));
  for (int q = 0; q < 16; q += 4) {
    const __m128 nd = _mm_add_ps(
        _mm_add_ps(_mm_mul_ps(_mm_load_ps(&rh.hit.Ng_x[q]), _mm_load_ps(&rh.ray.dir_x[q])),
                   _mm_mul_ps(_mm_load_ps(&rh.hit.Ng_y[q]), _mm_load_ps(&rh.ray.dir_y[q]))),
        _mm_mul_ps(_mm_load_ps(&rh.hit.Ng_z[q]), _mm_load_ps(&rh.ray.dir_z[q])));
    const __m128i geom = _mm_load_si128(reinterpret_cast<const __m128i*>(&rh.hit.geomID[q]));
    const __m128i v = _mm_load_si128(reinterpret_cast<const __m128i*>(&valid[q]));
    const __m128 hit = _mm_castsi128_ps(_mm_andnot_si128(_mm_cmpeq_epi32(geom, invalid), v));
    const __m128 b = _mm_andnot_ps(_mm_cmplt_ps(nd, _mm_setzero_ps()), hit);
    _mm_store_ps(reinterpret_cast<float*>(&back[q]), b);
    any = _mm_or_ps(any, b);
  }
  return _mm_movemask_ps(any) != 0;
}

// Traces one strip of 8 x 8 tiles (job.ty) across the view, tile by tile,
// calling on_packet(x0, y0, rayhit, valid) for each 4 x 4 packet (lanes in
// row-major order; a lane hit when valid and geomID != RTC_INVALID_GEOMETRY_ID),
// back faces culled when `cull_back_faces`. on_packet returns the lanes
// (bit i for lane i) whose hit it found to be a back face: the vector shader
// sees it in the values it loads anyway. Those lanes are traced again with
// culling and the packet handed over again; when on_packet cannot tell
// (returns -1), the lanes are found here (BackLanes).
// on_packet lags the tracing by one packet: on_traced(rayhit, valid) sees
// each packet as soon as it is traced and may start fetching what its
// shading will read (the hits' triangle records, a cache miss each on a
// large scene), which then arrives while the next packet is traced.
template <typename OnTraced, typename OnPacket>
void TraceTile(const RenderScene::Impl& s, const Rig& rig, const ViewRays& rays, const TileJob& job,
               float far, bool cull_back_faces, OnTraced on_traced, OnPacket on_packet) {
  RTCIntersectContext ctx, culled;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  culled = ctx;
  culled.filter = CullBackFaces;
  struct Packet {
    RTCRayHit16 rh;  // 64-byte aligned
    alignas(64) int valid[16];
    int x0, y0;
  };
  Packet ring[2];  // the packet traced last and the one before it
  alignas(64) int back[16];
  auto finish = [&](Packet& p) {
    const int found = on_packet(p.x0, p.y0, p.rh, p.valid);
    if (!cull_back_faces || found == 0) return;
    if (found > 0) {
      for (int i = 0; i < 16; ++i) back[i] = (found >> i) & 1 ? -1 : 0;
    } else if (!BackLanes(p.rh, p.valid, back)) {
      return;
    }
    RetraceCulled(back, s.scene, &culled, far, &p.rh);
    on_packet(p.x0, p.y0, p.rh, p.valid);
  };
  int traced = 0;
  for (int tx = 0; tx * kTile < rig.camera.width; ++tx) {
    for (int py = 0; py < kTile; py += kPacketH) {
      for (int px = 0; px < kTile; px += kPacketW) {
        int x0 = tx * kTile + px, y0 = job.ty * kTile + py;
        if (x0 >= rig.camera.width || y0 >= rig.camera.height) continue;
        Packet& p = ring[traced & 1];
        p.x0 = x0;
        p.y0 = y0;
        MakePacket(rays, rig.camera.width, rig.camera.height, x0, y0, far, &p.rh, p.valid);
        rtcIntersect16(p.valid, s.scene, &ctx, &p.rh);
        on_traced(p.rh, p.valid);
        if (traced > 0) finish(ring[(traced - 1) & 1]);
        ++traced;
      }
    }
  }
  if (traced > 0) finish(ring[(traced - 1) & 1]);
}

// Starts fetching the triangle records of a traced packet's hits.
inline void PrefetchRecords(const RenderScene::Impl& s, const RTCRayHit16& rh, const int* valid) {
  for (int i = 0; i < 16; ++i) {
    const unsigned g = rh.hit.geomID[i];
    if (!valid[i] || g == RTC_INVALID_GEOMETRY_ID) continue;
    _mm_prefetch(reinterpret_cast<const char*>(&s.tris[s.first_tri[g] + size_t(rh.hit.primID[i])]),
                 _MM_HINT_T0);
  }
}

// A task is one strip of tiles (8 rows of one view): strips own whole image
// rows, so threads never write the same cache line (per-tile tasks did, and
// two threads ran no faster than one on small scenes).
struct TileGrid {
  int strips_per_view, count;
  explicit TileGrid(const Rig& rig)
      : strips_per_view((rig.camera.height + kTile - 1) / kTile),
        count(strips_per_view * rig.views) {}
  TileJob operator[](int j) const { return {j / strips_per_view, j % strips_per_view}; }
};

// The squared longer axis of a hit's pixel footprint in level-0 texels
// (scene_impl.h MipLevel256), as a GPU takes it: from the differences of
// the texture coordinates across the hit's 2 x 2 pixel quad (coarse
// derivatives: the quad's top-left pixel against its right and lower
// neighbours), the triangle's plane extended to those pixels' rays. (ox, oy)
// is the hit's pixel's offset from the quad's top-left pixel (0 or 1 each), t
// its z-depth along its ray d, n its normal, nd = n . d. Unfused and in this
// order in both shaders.
inline float FootprintRho2(const RenderScene::Impl::Tri& tri, const ShadeParams& p, float ox,
                           float oy, float t, const float n[3], const float d[3], float nd,
                           float tex_w, float tex_h) {
  auto dot = [](const float* a, const float* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
  // The plane n . (X - o) = k (k = t nd) meets the ray r at o + k r / (n . r),
  // so across x the texel coordinate u changes by
  // k ((u0 + ux) / (nr + nx) - u0 / nr) = k (ux nr - u0 nx) / (nr (nr + nx))
  // for the quad's top-left ray r00 = d - ox ray_dx - oy ray_dy, u0 = grad_u
  // . r00, ux = grad_u . ray_dx, nr = n . r00, nx = n . ray_dx (and likewise
  // down, and for v): one division for the longer axis.
  const float nx = dot(n, p.ray_dx), ny = dot(n, p.ray_dy);
  const float ux = dot(tri.grad_u, p.ray_dx), uy = dot(tri.grad_u, p.ray_dy);
  const float vx = dot(tri.grad_v, p.ray_dx), vy = dot(tri.grad_v, p.ray_dy);
  const float nr = nd - ox * nx - oy * ny;
  const float u0 = dot(tri.grad_u, d) - ox * ux - oy * uy;
  const float v0 = dot(tri.grad_v, d) - ox * vx - oy * vy;
  // In level-0 texels.
  const float eux = (ux * nr - u0 * nx) * tex_w, evx = (vx * nr - v0 * nx) * tex_h;
  const float euy = (uy * nr - u0 * ny) * tex_w, evy = (vy * nr - v0 * ny) * tex_h;
  const float along_x = eux * eux + evx * evx, along_y = euy * euy + evy * evy;
  const float den_x = nr * (nr + nx), den_y = nr * (nr + ny);
  const float sq_x = den_x * den_x, sq_y = den_y * den_y;
  // along_x / sq_x > along_y / sq_y, without dividing (as the vector shader)
  const bool x_longer = along_x * sq_y > along_y * sq_x;
  const float k = t * nd;
  return (k * k) * ((x_longer ? along_x : along_y) / (x_longer ? sq_x : sq_y));
}

// The portable shader: one 16-ray packet whose top-left pixel is (x0, row0)
// of the strip (scene_impl.h has the AVX2 one, used where the CPU has it and
// Renderer::UsesVectorShading says).
void ShadePacket(const RenderScene::Impl& s, const ShadeParams& params, int x0, int row0,
                 const RTCRayHit16& rh, const int* valid, StripBuffer* strip) {
  for (int i = 0; i < 16; ++i) {
    size_t px = size_t(row0 + i / kPacketW) * strip->stride + x0 + i % kPacketW;
    if (!valid[i] || rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) {
      strip->depth[px] = 0.0f;
      strip->rgbx[px] = 0;
      continue;
    }
    // dir has z = -1 in the camera frame: t is z-depth; clipped as Habitat clips it.
    const float t = rh.ray.tfar[i];
    strip->depth[px] = std::min(t, params.max_depth);
    // The geometry is the material (scene_impl.h tris).
    const uint32_t material = rh.hit.geomID[i];
    const size_t index = s.first_tri[material] + size_t(rh.hit.primID[i]);
    const RenderScene::Impl::Tri& tri = s.tris[index];
    const RenderScene::Impl::Mat& mat = params.materials[material];
    float b1 = rh.hit.u[i], b2 = rh.hit.v[i], b0 = 1.0f - b1 - b2;
    const float n[3] = {rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]};
    const float d[3] = {rh.ray.dir_x[i], rh.ray.dir_y[i], rh.ray.dir_z[i]};
    // Unfused, in this order, in both shaders.
    const float nd = n[0] * d[0] + n[1] * d[1] + n[2] * d[2];
    float c[3] = {mat.color[0], mat.color[1], mat.color[2]};
    if (mat.texture >= 0) {
      // White x texture: the texel is the colour (habitat-sim's flat shading).
      const float ox = static_cast<float>(i % 2), oy = static_cast<float>(i / kPacketW % 2);
      const int l256 = MipLevel256(
          FootprintRho2(tri, params, ox, oy, t, n, d, nd, float(mat.tex_w), float(mat.tex_h)),
          mat.levels);
      // The hit point, then its UVs from the triangle's affine map.
      float hp[3];
      for (int k = 0; k < 3; ++k) hp[k] = params.ray_org[k] + t * d[k];
      const float u =
          tri.u0 + (tri.grad_u[0] * hp[0] + tri.grad_u[1] * hp[1] + tri.grad_u[2] * hp[2]);
      const float v =
          tri.v0 + (tri.grad_v[0] * hp[0] + tri.grad_v[1] * hp[1] + tri.grad_v[2] * hp[2]);
      uint32_t texel = Sample(s.texels.data(), s.textures[mat.texture], mat.sampler, l256, u, v);
      for (int k = 0; k < 3; ++k)
        c[k] = static_cast<float>((texel >> (8 * k)) & 0xff) * (1.0f / 255.0f);
    } else if (params.vertex_colors) {
      const uint8_t* vc = &s.tri_colors[9 * index];
      for (int k = 0; k < 3; ++k)
        c[k] *= (b0 * vc[k] + b1 * vc[3 + k] + b2 * vc[6 + k]) * (1.0f / 255.0f);
    }
    if (params.headlight) {
      const float nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
      const float dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
      float cosine = std::abs(nd) / std::sqrt(nn * dd);
      float shade = 0.35f + 0.65f * cosine;
      c[0] *= shade;
      c[1] *= shade;
      c[2] *= shade;
    }
    uint32_t rgbx = 0;
    for (int k = 0; k < 3; ++k) {
      rgbx |= static_cast<uint32_t>(std::min(std::max(c[k], 0.0f), 1.0f) * 255.0f + 0.5f)
              << (8 * k);
    }
    strip->rgbx[px] = rgbx;
  }
}

// Copies the shaded strip of rows y0 .. y0 + 7 into the view, whole rows at a time.
void CopyStrip(const StripBuffer& strip, int y0, bool avx2, View* view) {
  const int W = view->width;
  for (int r = 0; r < kStripRows && y0 + r < view->height; ++r) {
    size_t row = size_t(y0 + r) * W;
    std::memcpy(&view->depth[row], &strip.depth[size_t(r) * strip.stride], sizeof(float) * W);
    const uint32_t* src = &strip.rgbx[size_t(r) * strip.stride];
    uint8_t* dst = &view->rgb[3 * row];
    if (avx2) {
      PackRgbAvx2(src, W, dst);
    } else {
      PackRgb(src, W, dst);
    }
  }
}

bool CpuHasAvx2() {
  static const bool kHas = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return kHas;
}

}  // namespace

RenderScene::~RenderScene() = default;

size_t RenderScene::triangle_count() const { return impl_->triangles; }

size_t RenderScene::memory_bytes() const {
  const Impl& s = *impl_;
  constexpr size_t kBvhBytesPerTriangle = 64;  // Embree's high-quality BVH4, measured order
  return s.tris.size() * sizeof(Impl::Tri) + 4 * s.first_tri.size() + s.tri_colors.size() +
         s.texels.size() + 2 * s.materials[0].size() * sizeof(Impl::Mat) +
         s.triangles * (kBvhBytesPerTriangle + 12);
}

namespace {

// Decodes every texture of `m` into `s` and builds its mip levels.
Status BuildTextures(const SceneMesh& m, const std::string& origin, RenderScene::Impl* out) {
  using Impl = RenderScene::Impl;
  Impl& s = *out;
  for (size_t i = 0; i < m.textures.size(); ++i) {
    const Texture& t = m.textures[i];
    int w = 0, h = 0, n = 0;
    stbi_uc* px =
        stbi_load_from_memory(t.bytes.data(), static_cast<int>(t.bytes.size()), &w, &h, &n, 4);
    if (px == nullptr) {
      return Status::InvalidArgument(origin + ": texture " + std::to_string(i) + " ('" + t.name +
                                     "', " + t.mime +
                                     ") cannot be decoded: " + stbi_failure_reason());
    }
    Impl::Tex tex;
    Impl::Level& l0 = tex.level[0];
    l0.w = w;
    l0.h = h;
    l0.wmask = (w & (w - 1)) == 0 ? w - 1 : -1;
    l0.hmask = (h & (h - 1)) == 0 ? h - 1 : -1;
    l0.wshift = l0.wmask >= 0 ? __builtin_ctz(static_cast<unsigned>(w)) : -1;
    l0.offset = s.texels.size() / 4;
    tex.levels = 1;
    s.texels.insert(s.texels.end(), px, px + size_t(w) * h * 4);
    stbi_image_free(px);
    BuildMipLevels(&tex, &s.texels);
    for (int l = 0; l < Impl::kMaxMipLevels; ++l) {
      // < 2^31 whenever the vector path runs (it checks the texel count)
      s.level_offsets.push_back(static_cast<int>(tex.level[std::min(l, tex.levels - 1)].offset));
    }
    s.textures.push_back(tex);
  }
  return Status::Ok();
}

// The materials under both untextured rules (Impl::materials).
void BuildMaterials(const SceneMesh& m, RenderScene::Impl* out) {
  using Impl = RenderScene::Impl;
  Impl& s = *out;
  for (const Material& mat : m.materials) {
    Impl::Mat rm{};
    rm.texture = mat.texture;
    rm.levels = 1;
    rm.sampler = mat.sampler;
    if (mat.texture >= 0) {
      const Impl::Tex& t = s.textures[mat.texture];
      rm.tex_w = t.level[0].w;
      rm.tex_h = t.level[0].h;
      rm.tex_offset = static_cast<int>(t.level[0].offset);  // < 2^31 whenever the vector path runs
      rm.levels = t.levels;
      rm.clamp_u = mat.sampler.wrap_u == TextureWrap::kClampToEdge ? -1 : 0;
      rm.clamp_v = mat.sampler.wrap_v == TextureWrap::kClampToEdge ? -1 : 0;
    }
    for (int rule = 0; rule < 2; ++rule) {
      const std::array<float, 4>& c = rule == 0 ? mat.base_color : mat.ambient_color;
      for (int k = 0; k < 3; ++k) rm.color[k] = c[k];
      s.materials[rule].push_back(rm);
    }
  }
}

// The per-triangle shading records and vertex colours, grouped by material
// (Impl::tris); `order` gets the mesh's triangles in that order.
void BuildTriangles(const SceneMesh& m, RenderScene::Impl* out, std::vector<uint32_t>* order) {
  using Impl = RenderScene::Impl;
  Impl& s = *out;
  s.triangles = m.triangle_count();
  // A counting sort by material, stable: the mesh's order within each.
  s.first_tri.assign(m.materials.size() + 1, 0);
  for (size_t t = 0; t < s.triangles; ++t) ++s.first_tri[m.material_ids[t] + 1];
  for (size_t k = 1; k < s.first_tri.size(); ++k) s.first_tri[k] += s.first_tri[k - 1];
  order->resize(s.triangles);
  std::vector<uint32_t> next(s.first_tri.begin(), s.first_tri.end() - 1);
  for (size_t t = 0; t < s.triangles; ++t) (*order)[next[m.material_ids[t]]++] = uint32_t(t);
  for (uint32_t material = 0; material < m.materials.size(); ++material) {
    // A material without UVs to sample cannot use its texture.
    if (m.uvs.empty() && s.materials[0][material].texture >= 0) {
      for (auto& mats : s.materials) mats[material].texture = -1;
    }
  }
  s.tris.assign(s.triangles, Impl::Tri{});
  for (size_t k = 0; k < s.triangles; ++k) {
    const uint32_t t = (*order)[k];
    if (s.materials[0][m.material_ids[t]].texture >= 0) s.tris[k] = AffineUvs(m, t);
  }
  for (const Impl::Mat& mat : s.materials[0]) {
    if (mat.texture < 0) continue;
    s.vector_samplers &= mat.sampler.IsLinear() &&
                         mat.sampler.wrap_u != TextureWrap::kMirroredRepeat &&
                         mat.sampler.wrap_v != TextureWrap::kMirroredRepeat;
  }
  if (!m.colors.empty()) {
    s.tri_colors.resize(9 * s.triangles);
    for (size_t k = 0; k < s.triangles; ++k) {
      const uint32_t t = (*order)[k];
      for (int c = 0; c < 3; ++c) {
        for (int i = 0; i < 3; ++i)
          s.tri_colors[9 * k + 3 * c + i] = m.colors[4 * m.indices[3 * t + c] + i];
      }
    }
  }
}

// The Embree device and scene: one geometry a material (geomID = material
// id), each with that material's triangles in `order`'s order (Impl::tris),
// all over one vertex buffer.
Status BuildEmbree(const SceneMesh& m, const std::vector<uint32_t>& order,
                   const std::string& origin, RenderScene::Impl* out) {
  RenderScene::Impl& s = *out;
  s.device = rtcNewDevice(nullptr);
  if (!s.device) return Status::Internal("cannot create an Embree device");
  s.scene = rtcNewScene(s.device);
  rtcSetSceneBuildQuality(s.scene, RTC_BUILD_QUALITY_HIGH);
  rtcSetSceneFlags(s.scene, RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);  // CullBackFaces
  // Shared by the geometries (reference counted: freed with the last); the
  // float past the end lets Embree read the last vertex with a 16-byte load.
  const size_t vertex_bytes = m.positions.size() * sizeof(float);
  RTCBuffer vertices = rtcNewBuffer(s.device, vertex_bytes + sizeof(float));
  if (!vertices) return Status::Internal(origin + ": Embree buffer allocation failed");
  std::memcpy(rtcGetBufferData(vertices), m.positions.data(), vertex_bytes);
  bool ok = true;
  for (uint32_t material = 0; ok && material + 1 < s.first_tri.size(); ++material) {
    const uint32_t first = s.first_tri[material], count = s.first_tri[material + 1] - first;
    if (count == 0) continue;
    RTCGeometry geom = rtcNewGeometry(s.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, vertices, 0,
                         3 * sizeof(float), m.vertex_count());
    uint32_t* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), count));
    if (idx) {
      for (uint32_t k = 0; k < count; ++k)
        std::memcpy(idx + 3 * k, &m.indices[3 * size_t(order[first + k])], 3 * sizeof(uint32_t));
      rtcCommitGeometry(geom);
      rtcAttachGeometryByID(s.scene, geom, material);
    }
    ok = idx != nullptr;
    rtcReleaseGeometry(geom);
  }
  rtcReleaseBuffer(vertices);
  if (!ok) return Status::Internal(origin + ": Embree buffer allocation failed");
  rtcCommitScene(s.scene);
  if (rtcGetDeviceError(s.device) != RTC_ERROR_NONE)
    return Status::Internal(origin + ": Embree scene build failed");
  return Status::Ok();
}

}  // namespace

Result<std::unique_ptr<RenderScene>> RenderScene::Build(const SceneMesh& m,
                                                        const std::string& origin) {
  std::unique_ptr<RenderScene> rs(new RenderScene());
  rs->impl_ = std::make_unique<Impl>();
  if (m.triangle_count() == 0) return Status::InvalidArgument(origin + ": no triangles to render");
  RETURN_IF_ERROR(BuildTextures(m, origin, rs->impl_.get()));
  BuildMaterials(m, rs->impl_.get());
  std::vector<uint32_t> order;  // the mesh's triangles grouped by material
  BuildTriangles(m, rs->impl_.get(), &order);
  RETURN_IF_ERROR(BuildEmbree(m, order, origin, rs->impl_.get()));
  return rs;
}

struct Renderer::Strips {
  std::vector<StripBuffer> buffers;  // by worker index
};

Renderer::Renderer(const RenderScene& scene, const RenderOptions& options, ThreadPool* pool)
    : scene_(scene),
      options_(options),
      own_pool_(pool ? nullptr : NewRenderPool(options.threads)),
      pool_(pool ? pool : own_pool_.get()),
      strips_(std::make_unique<Strips>()) {
  strips_->buffers.resize(pool_->threads());
}

std::unique_ptr<ThreadPool> NewRenderPool(int threads) {
  auto pool = std::make_unique<ThreadPool>(threads);
  pool->SetThreadInit(SetFloatModes);
  return pool;
}

Renderer::~Renderer() = default;

bool Renderer::UsesVectorShading() const {
  const RenderScene::Impl& s = scene_.impl();
  // The vector path gathers texels by 32-bit index, draws no vertex colours
  // and implements trilinear filtering with repeat and clamp wrapping.
  return CpuHasAvx2() && !options_.scalar_shading && !DrawsVertexColors() && s.vector_samplers &&
         s.texels.size() / 4 < (1ull << 31);
}

bool Renderer::DrawsVertexColors() const {
  return !scene_.impl().tri_colors.empty() && options_.untextured == UntexturedRule::kBase;
}

Observation Renderer::Render(const Rig& rig, const Pose& pose) {
  Observation obs;
  RenderInto(rig, pose, &obs);
  return obs;
}

void Renderer::RenderInto(const Rig& rig, const Pose& pose, Observation* out) {
  const RenderScene::Impl& s = scene_.impl();
  const int W = rig.camera.width, H = rig.camera.height;
  Observation& obs = *out;
  CHECK(rig.views >= 1 && rig.views <= kMaxViews);
  obs.views.resize(rig.views);
  std::array<ViewRays, kMaxViews> rays;  // on the stack: RenderInto allocates nothing
  for (int k = 0; k < rig.views; ++k) {
    View& v = obs.views[k];
    v.width = W;
    v.height = H;
    v.yaw_offset = rig.ViewYaw(k);
    v.rgb.resize(size_t(W) * H * 3);  // every pixel is written below: no clearing
    v.depth.resize(size_t(W) * H);
    rays[k] = MakeViewRays(rig, pose, k);
  }
  std::array<ShadeParams, kMaxViews> params;  // by view
  for (int k = 0; k < rig.views; ++k) {
    ShadeParams& p = params[k];
    p.materials = s.materials[static_cast<int>(options_.untextured)].data();
    p.vertex_colors = DrawsVertexColors();
    p.headlight = options_.headlight;
    p.cull_back_faces = options_.cull_back_faces;
    p.max_depth = static_cast<float>(options_.max_depth_m);
    std::copy(rays[k].org, rays[k].org + 3, p.ray_org);
    std::copy(rays[k].dx, rays[k].dx + 3, p.ray_dx);
    std::copy(rays[k].dy, rays[k].dy + 3, p.ray_dy);
  }
  const bool vector_shading = UsesVectorShading();
  const bool avx2_copy = CpuHasAvx2() && !options_.scalar_shading;
  const TileGrid tiles(rig);
  // One strip buffer per worker, sized here: a worker that gets its first
  // task in a later call (a busy machine) allocates nothing then.
  for (StripBuffer& b : strips_->buffers) {
    if (b.stride != (W + kPacketW - 1) / kPacketW * kPacketW) b.Reset(W);
  }
  auto shade_strip = [&](int j, int worker) {
    StripBuffer& strip = strips_->buffers[worker];
    const TileJob job = tiles[j];
    const int strip_y0 = job.ty * kStripRows;
    const ShadeParams& p = params[job.view];
    TraceTile(
        s, rig, rays[job.view], job, kRayFar, options_.cull_back_faces,
        [&](const RTCRayHit16& rh, const int* valid) { PrefetchRecords(s, rh, valid); },
        [&](int x0, int y0, const RTCRayHit16& rh, const int* valid) {
          if (vector_shading) return ShadePacketAvx2(s, p, x0, y0 - strip_y0, rh, valid, &strip);
          ShadePacket(s, p, x0, y0 - strip_y0, rh, valid, &strip);
          return -1;  // TraceTile finds the back faces
        });
    CopyStrip(strip, strip_y0, avx2_copy, &obs.views[job.view]);
  };
  // By reference: a std::function holding the lambda itself would allocate.
  pool_->ParallelFor(tiles.count, std::ref(shade_strip));
}

int64_t Renderer::TraceOnly(const Rig& rig, const Pose& pose, bool cull_back_faces) {
  const RenderScene::Impl& s = scene_.impl();
  const TileGrid tiles(rig);
  CHECK(rig.views >= 1 && rig.views <= kMaxViews);
  std::array<ViewRays, kMaxViews> rays;
  for (int k = 0; k < rig.views; ++k) rays[k] = MakeViewRays(rig, pose, k);
  std::vector<int64_t> hits(pool_->threads(), 0);
  pool_->ParallelFor(tiles.count, [&](int j, int worker) {
    const TileJob job = tiles[j];
    int64_t local = 0;  // per task: workers' counters share a cache line
    int last_x = -1, last_y = -1, last_hits = 0;
    TraceTile(
        s, rig, rays[job.view], job, kRayFar, cull_back_faces,  // the same rays and far limit
        [](const RTCRayHit16&, const int*) {},                  // nothing to fetch
        [&](int x0, int y0, const RTCRayHit16& rh, const int* valid) {
          int hits = 0;
          for (int i = 0; i < 16; ++i)
            hits += valid[i] && rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
          // A packet traced again comes again: count its last tracing.
          if (x0 == last_x && y0 == last_y) local -= last_hits;
          local += hits;
          last_x = x0, last_y = y0, last_hits = hits;
          return -1;  // TraceTile finds the back faces
        });
    hits[worker] += local;
  });
  int64_t total = 0;
  for (int64_t h : hits) total += h;
  return total;
}

}  // namespace agnav::render
