#include "render/renderer.h"

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <stb/stb_image.h>
#include <xmmintrin.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace agnav::render {

// Decoded textures and a copy of the per-vertex shading data.
struct RenderScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<uint32_t> indices;
  std::vector<float> uvs;          // 2 per vertex or empty
  std::vector<uint8_t> colors;     // 4 per vertex or empty
  std::vector<uint32_t> material_ids;
  struct Mat {
    float base[3];
    int texture;
  };
  std::vector<Mat> materials;
  struct Tex {
    int w = 0, h = 0;
    std::vector<uint8_t> rgba;
  };
  std::vector<Tex> textures;

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

namespace {

constexpr int kTile = 8;  // tiles of 8 x 8 pixels; one 8-wide packet a row

void SetFloatModes() {
  // Denormals slow traversal down; Embree asks for FTZ/DAZ in every thread.
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

inline void Sample(const RenderScene::Impl::Tex& t, float u, float v, float out[3]) {
  // Pack UVs follow OpenGL: v = 0 is the bottom row. Texel centres at +0.5.
  float x = u * t.w - 0.5f, y = (1.0f - v) * t.h - 0.5f;
  float fx = std::floor(x), fy = std::floor(y);
  float ax = x - fx, ay = y - fy;
  auto wrap = [](int i, int n) { i %= n; return i < 0 ? i + n : i; };
  int x0 = wrap(static_cast<int>(fx), t.w), x1 = wrap(x0 + 1, t.w);
  int y0 = wrap(static_cast<int>(fy), t.h), y1 = wrap(y0 + 1, t.h);
  const uint8_t* p00 = &t.rgba[4 * (size_t(y0) * t.w + x0)];
  const uint8_t* p10 = &t.rgba[4 * (size_t(y0) * t.w + x1)];
  const uint8_t* p01 = &t.rgba[4 * (size_t(y1) * t.w + x0)];
  const uint8_t* p11 = &t.rgba[4 * (size_t(y1) * t.w + x1)];
  for (int c = 0; c < 3; ++c) {
    float top = p00[c] + (p10[c] - p00[c]) * ax;
    float bot = p01[c] + (p11[c] - p01[c]) * ax;
    out[c] = (top + (bot - top) * ay) * (1.0f / 255.0f);
  }
}

struct TileJob {
  int view, tx, ty;
};

// Fills a packet with the rays of pixels (x0 .. x0+7, y) of view k.
void MakePacket(const Rig& rig, const Pose& pose, int k, int x0, int y, float max_depth, RTCRayHit8* rh,
                int valid[8]) {
  const PinholeCamera& cam = rig.camera;
  Vec3 origin = rig.CameraWorld(pose);
  double yaw = pose.yaw + rig.ViewYaw(k);
  double c = std::cos(yaw), s = std::sin(yaw);
  double th = cam.TanHalfH(), tv = cam.TanHalfV();
  double cy = (1 - 2 * (y + 0.5) / cam.height) * tv;
  for (int i = 0; i < 8; ++i) {
    int x = x0 + i;
    valid[i] = (x < cam.width && y < cam.height) ? -1 : 0;
    double cx = (2 * (x + 0.5) / cam.width - 1) * th;
    // RotateY of (cx, cy, -1).
    rh->ray.org_x[i] = static_cast<float>(origin[0]);
    rh->ray.org_y[i] = static_cast<float>(origin[1]);
    rh->ray.org_z[i] = static_cast<float>(origin[2]);
    rh->ray.dir_x[i] = static_cast<float>(c * cx - s);
    rh->ray.dir_y[i] = static_cast<float>(cy);
    rh->ray.dir_z[i] = static_cast<float>(-s * cx - c);
    rh->ray.tnear[i] = 0.0f;
    rh->ray.tfar[i] = max_depth;
    rh->ray.time[i] = 0.0f;
    rh->ray.mask[i] = 0xFFFFFFFFu;  // Debian's Embree is built with ray masks on
    rh->ray.id[i] = 0;
    rh->ray.flags[i] = 0;
    rh->hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    rh->hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
}

std::vector<TileJob> Tiles(const Rig& rig) {
  std::vector<TileJob> jobs;
  int tw = (rig.camera.width + kTile - 1) / kTile, th = (rig.camera.height + kTile - 1) / kTile;
  for (int k = 0; k < rig.views; ++k) {
    for (int ty = 0; ty < th; ++ty) {
      for (int tx = 0; tx < tw; ++tx) jobs.push_back({k, tx, ty});
    }
  }
  return jobs;
}

}  // namespace

RenderScene::~RenderScene() = default;

size_t RenderScene::triangle_count() const { return impl_->indices.size() / 3; }

Result<std::unique_ptr<RenderScene>> RenderScene::Build(const SceneMesh& m, const std::string& origin) {
  std::unique_ptr<RenderScene> rs(new RenderScene());
  rs->impl_ = std::make_unique<Impl>();
  Impl& s = *rs->impl_;
  if (m.triangle_count() == 0) return Status::InvalidArgument(origin + ": no triangles to render");
  for (size_t i = 0; i < m.textures.size(); ++i) {
    const Texture& t = m.textures[i];
    int w = 0, h = 0, n = 0;
    stbi_uc* px = stbi_load_from_memory(t.bytes.data(), static_cast<int>(t.bytes.size()), &w, &h, &n, 4);
    if (px == nullptr) {
      return Status::InvalidArgument(origin + ": texture " + std::to_string(i) + " ('" + t.name + "', " +
                                     t.mime + ") cannot be decoded: " + stbi_failure_reason());
    }
    Impl::Tex tex;
    tex.w = w;
    tex.h = h;
    tex.rgba.assign(px, px + size_t(w) * h * 4);
    stbi_image_free(px);
    s.textures.push_back(std::move(tex));
  }
  for (const Material& mat : m.materials) {
    s.materials.push_back({{mat.base_color[0], mat.base_color[1], mat.base_color[2]}, mat.texture});
  }
  s.indices = m.indices;
  s.uvs = m.uvs;
  s.colors = m.colors;
  s.material_ids = m.material_ids;

  s.device = rtcNewDevice(nullptr);
  if (!s.device) return Status::Internal("cannot create an Embree device");
  s.scene = rtcNewScene(s.device);
  rtcSetSceneBuildQuality(s.scene, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry geom = rtcNewGeometry(s.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  float* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                         3 * sizeof(float), m.vertex_count()));
  uint32_t* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                 3 * sizeof(uint32_t), m.triangle_count()));
  if (!v || !idx) {
    rtcReleaseGeometry(geom);
    return Status::Internal(origin + ": Embree buffer allocation failed");
  }
  std::memcpy(v, m.positions.data(), m.positions.size() * sizeof(float));
  std::memcpy(idx, m.indices.data(), m.indices.size() * sizeof(uint32_t));
  rtcCommitGeometry(geom);
  rtcAttachGeometry(s.scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(s.scene);
  if (rtcGetDeviceError(s.device) != RTC_ERROR_NONE) return Status::Internal(origin + ": Embree scene build failed");
  return rs;
}

Renderer::Renderer(const RenderScene& scene, const RenderOptions& options)
    : scene_(scene), options_(options), pool_(options.threads) {
  pool_.SetThreadInit(SetFloatModes);
}

Renderer::~Renderer() = default;

Observation Renderer::Render(const Rig& rig, const Pose& pose) {
  const RenderScene::Impl& s = scene_.impl();
  const int W = rig.camera.width, H = rig.camera.height;
  Observation obs;
  obs.views.resize(rig.views);
  for (int k = 0; k < rig.views; ++k) {
    View& v = obs.views[k];
    v.width = W;
    v.height = H;
    v.yaw_offset = rig.ViewYaw(k);
    v.rgb.assign(size_t(W) * H * 3, 0);
    v.depth.assign(size_t(W) * H, 0.0f);
  }
  const float max_depth = static_cast<float>(options_.max_depth_m);
  const bool headlight = options_.headlight;
  std::vector<TileJob> jobs = Tiles(rig);
  pool_.ParallelFor(static_cast<int>(jobs.size()), [&](int j, int) {
    const TileJob& job = jobs[j];
    View& view = obs.views[job.view];
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(32) RTCRayHit8 rh;
    alignas(32) int valid[8];
    for (int row = 0; row < kTile; ++row) {
      int y = job.ty * kTile + row;
      if (y >= H) break;
      int x0 = job.tx * kTile;
      MakePacket(rig, pose, job.view, x0, y, max_depth, &rh, valid);
      rtcIntersect8(valid, s.scene, &ctx, &rh);
      for (int i = 0; i < 8; ++i) {
        if (!valid[i] || rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) continue;
        size_t px = size_t(y) * W + x0 + i;
        view.depth[px] = rh.ray.tfar[i];  // dir has z = -1 in the camera frame: t is z-depth
        uint32_t prim = rh.hit.primID[i];
        float b1 = rh.hit.u[i], b2 = rh.hit.v[i], b0 = 1.0f - b1 - b2;
        const uint32_t* tri = &s.indices[3 * size_t(prim)];
        const RenderScene::Impl::Mat& mat = s.materials[s.material_ids[prim]];
        float c[3] = {mat.base[0], mat.base[1], mat.base[2]};
        if (mat.texture >= 0 && !s.uvs.empty()) {
          float tu = b0 * s.uvs[2 * tri[0]] + b1 * s.uvs[2 * tri[1]] + b2 * s.uvs[2 * tri[2]];
          float tv = b0 * s.uvs[2 * tri[0] + 1] + b1 * s.uvs[2 * tri[1] + 1] + b2 * s.uvs[2 * tri[2] + 1];
          float t[3];
          Sample(s.textures[mat.texture], tu, tv, t);
          for (int k = 0; k < 3; ++k) c[k] *= t[k];
        }
        if (!s.colors.empty()) {
          for (int k = 0; k < 3; ++k) {
            c[k] *= (b0 * s.colors[4 * tri[0] + k] + b1 * s.colors[4 * tri[1] + k] + b2 * s.colors[4 * tri[2] + k]) *
                    (1.0f / 255.0f);
          }
        }
        if (headlight) {
          float nx = rh.hit.Ng_x[i], ny = rh.hit.Ng_y[i], nz = rh.hit.Ng_z[i];
          float dx = rh.ray.dir_x[i], dy = rh.ray.dir_y[i], dz = rh.ray.dir_z[i];
          float cosine = std::abs(nx * dx + ny * dy + nz * dz) /
                         std::sqrt((nx * nx + ny * ny + nz * nz) * (dx * dx + dy * dy + dz * dz));
          float shade = 0.35f + 0.65f * cosine;
          for (float& ch : c) ch *= shade;
        }
        uint8_t* out = &view.rgb[3 * px];
        for (int k = 0; k < 3; ++k) out[k] = static_cast<uint8_t>(std::clamp(c[k], 0.0f, 1.0f) * 255.0f + 0.5f);
      }
    }
  });
  return obs;
}

int64_t Renderer::TraceOnly(const Rig& rig, const Pose& pose) {
  const RenderScene::Impl& s = scene_.impl();
  const float max_depth = static_cast<float>(options_.max_depth_m);
  std::vector<TileJob> jobs = Tiles(rig);
  std::vector<int64_t> hits(pool_.threads(), 0);
  pool_.ParallelFor(static_cast<int>(jobs.size()), [&](int j, int worker) {
    const TileJob& job = jobs[j];
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(32) RTCRayHit8 rh;
    alignas(32) int valid[8];
    for (int row = 0; row < kTile; ++row) {
      int y = job.ty * kTile + row;
      if (y >= rig.camera.height) break;
      MakePacket(rig, pose, job.view, job.tx * kTile, y, max_depth, &rh, valid);
      rtcIntersect8(valid, s.scene, &ctx, &rh);
      for (int i = 0; i < 8; ++i) hits[worker] += valid[i] && rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
    }
  });
  int64_t total = 0;
  for (int64_t h : hits) total += h;
  return total;
}

}  // namespace agnav::render
