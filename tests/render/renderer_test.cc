#include "render/renderer.h"

#include <limits>

#include "render/scene_impl.h"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <type_traits>

#include "base/png.h"
#include "tests/scene_builder.h"
#include "tests/test_util.h"

// Counts heap allocations while armed (every thread), for the no-allocation contract.
namespace {

// Regression: RenderScene::Impl owns Embree handles and was copyable, so a
// copy released them twice.
static_assert(!std::is_copy_constructible_v<agnav::render::RenderScene::Impl> &&
                  !std::is_copy_assignable_v<agnav::render::RenderScene::Impl>,
              "RenderScene::Impl must not be copied");

std::atomic<bool> g_count_allocations{false};
std::atomic<int64_t> g_allocations{0};
}  // namespace

void* operator new(size_t size) {
  if (g_count_allocations.load(std::memory_order_relaxed)) g_allocations++;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
// Not inlined: GCC would then see free() of a pointer from operator new and
// warn (-Wmismatched-new-delete), not knowing this new is malloc.
__attribute__((noinline)) void operator delete(void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, size_t) noexcept { std::free(p); }

namespace agnav::render {
namespace {

std::unique_ptr<RenderScene> Build(const SceneMesh& m) {
  auto s = RenderScene::Build(m, "test");
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return std::move(s).value();
}

Rig OneView(int w, int h) {
  Rig rig;
  rig.views = 1;
  rig.camera.width = w;
  rig.camera.height = h;
  return rig;
}

// A cube room of half size a around the camera at (c, 1.25, c'), faces inward.
SceneMesh CubeRoom(float a, float cx = 0, float cz = 0) {
  float cy = 1.25f;
  return testing::SceneBuilder().Room({cx - a, cy - a, cz - a}, {cx + a, cy + a, cz + a}).Build();
}

TEST(RendererTest, PlaneAtKnownDistanceHasThatDepthEverywhere) {
  const float d = 3.7f;
  auto scene =
      Build(testing::SceneBuilder().Quad({-50, -50, -d}, {100, 0, 0}, {0, 100, 0}).Build());
  Renderer r(*scene, RenderOptions{});
  Rig rig = OneView(64, 48);
  rig.camera.hfov_deg = 100;
  Observation obs = r.Render(rig, Pose{{0, 0, 0}, 0});
  for (float z : obs.views[0].depth) ASSERT_NEAR(z, d, 1e-4);
  // Beyond max depth, as Habitat's depth sensor: clipped to it (valid), and
  // the surface is still drawn in RGB.
  RenderOptions near;
  near.max_depth_m = 3.0;
  Renderer r2(*scene, near);
  Observation far = r2.Render(rig, Pose{{0, 0, 0}, 0});
  for (float z : far.views[0].depth) ASSERT_EQ(z, 3.0f);
  EXPECT_EQ(far.views[0].rgb, obs.views[0].rgb);
}

// Regression: rays stopped at max_depth_m, so a wall 28 m down a hall was
// black in RGB and read depth 0 (invalid). Habitat draws every surface and
// clips depth: the red wall is at the image centre and reads 10 m.
TEST(RendererTest, ARedWallFarDownAHallIsDrawnAndItsDepthClipped) {
  testing::SceneBuilder b;
  Material red;
  red.base_color = {1, 0, 0, 1};
  b.AddMaterial(red);
  b.Floor(-1, -30, 1, 1);                                         // the hall's floor
  b.Quad({-1, 0, -28}, {2, 0, 0}, {0, 2.5f, 0}, /*material=*/1);  // facing +z: the camera
  auto scene = Build(b.Build());
  RenderOptions o;
  o.scalar_shading = true;
  Renderer r(*scene, o);
  Rig rig = OneView(64, 64);
  Observation obs = r.Render(rig, Pose{{0, 0, 0}, 0});  // camera at 1.25 m, looking along -z
  const View& v = obs.views[0];
  const size_t centre = size_t(32) * 64 + 32;
  EXPECT_EQ(v.depth[centre], 10.0f);  // 28 m, clipped: valid
  EXPECT_GT(v.rgb[3 * centre], 200);  // red, not black
  EXPECT_LT(v.rgb[3 * centre + 1], 50);
  EXPECT_EQ(v.depth[0], 0.0f);  // the top-left corner sees no surface at all: 0 (invalid)
}

TEST(RendererTest, BoxRoomSeenFromItsCentre) {
  // With a 90 degree square view, the wall straight ahead is nearest for
  // every pixel, so all four views see z-depth = a everywhere.
  auto scene = Build(CubeRoom(2.0f));
  Renderer r(*scene, RenderOptions{});
  Rig rig;
  rig.camera.width = rig.camera.height = 32;
  Observation obs = r.Render(rig, Pose{{0, 0, 0}, M_PI / 2});  // axis-aligned views
  ASSERT_EQ(obs.views.size(), 4u);
  for (const View& v : obs.views) {
    for (float z : v.depth) ASSERT_NEAR(z, 2.0f, 1e-4);
  }
}

TEST(RendererTest, CheckerTextureAtKnownPixels) {
  // 2x2 texture, rows top to bottom: red green / blue white. A wall at
  // z = -1 spanning exactly the 90 degree view; rendered at 2x2, each pixel
  // centre falls on one texel centre.
  std::vector<uint8_t> px = {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255};
  auto png = EncodePng({2, 2, 3, 8}, px);
  testing::SceneBuilder b;
  b.AddTexture({"checker", "image/png", *png}).AddMaterial({"checker", {1, 1, 1, 1}, 0});
  b.Quad({-1, 0.25f, -1}, {2, 0, 0}, {0, 2, 0}, /*material=*/1);
  auto scene = Build(b.Build());
  Renderer r(*scene, RenderOptions{});
  Observation obs = r.Render(OneView(2, 2), Pose{{0, 0, 0}, 0});
  const auto& rgb = obs.views[0].rgb;
  const int expect[4][3] = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {255, 255, 255}};
  for (int p = 0; p < 4; ++p) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(rgb[3 * p + c], expect[p][c], 1) << "pixel " << p;
  }
  // A textured material is its texture alone (habitat-sim's flat shading:
  // white x texture): the base colour does not tint it; repeat wrapping
  // tiles it.
  testing::SceneBuilder b2;
  b2.AddTexture({"checker", "image/png", *png}).AddMaterial({"tint", {0.5f, 1, 1, 1}, 0});
  b2.Quad({-1, 0.25f, -1}, {2, 0, 0}, {0, 2, 0}, 1);
  SceneMesh m2 = b2.Build();
  for (float& uv : m2.uvs)
    uv *= 2;  // two repeats: pixel (0,0) now samples texel (0,0) of the tile again
  auto scene2 = Build(m2);
  Renderer r2(*scene2, RenderOptions{});
  Observation o2 = r2.Render(OneView(4, 4), Pose{{0, 0, 0}, 0});
  EXPECT_NEAR(o2.views[0].rgb[0], 255, 1);
  EXPECT_NEAR(o2.views[0].rgb[1], 0, 1);
}

TEST(RendererTest, BilinearWeightsComeIn256thsInBothShaders) {
  // A black and a white texel, one row; the wall spans the view, so pixel
  // centres sit at u = 1/8, 3/8, 5/8, 7/8, shifted here by 0.0375: texel
  // coordinates -0.175, 0.325, 0.825, 1.325 (wrapping at both ends).
  // Weights 1/256 apart and rounded (0.825 * 256 = 211.2 -> 211, 0.325 *
  // 256 -> 83), the sums rounded: (255 * 45 + 128) >> 8 = 45, (255 * 83 +
  // 128) >> 8 = 83, (255 * 211 + 128) >> 8 = 210, (255 * 173 + 128) >> 8 =
  // 172: exact bilinear rounded (45.3, 83.2, 210.4, 172.1). Truncating, as
  // before, gave 44, 82, 210, 172: darker.
  std::vector<uint8_t> px = {0, 0, 0, 255, 255, 255};
  auto png = EncodePng({2, 1, 3, 8}, px);
  testing::SceneBuilder b;
  b.AddTexture({"bw", "image/png", *png}).AddMaterial({"bw", {1, 1, 1, 1}, 0});
  b.Quad({-1, 0.25f, -1}, {2, 0, 0}, {0, 2, 0}, 1);
  SceneMesh m = b.Build();
  for (size_t i = 0; i < m.uvs.size(); i += 2) m.uvs[i] += 0.0375f;
  auto scene = Build(m);
  for (bool scalar : {false, true}) {
    RenderOptions o;
    o.scalar_shading = scalar;
    Renderer r(*scene, o);
    Observation obs = r.Render(OneView(4, 4), Pose{{0, 0, 0}, 0});
    const int expect[4] = {45, 83, 210, 172};
    for (int y = 0; y < 4; ++y) {
      for (int x = 0; x < 4; ++x) {
        for (int c = 0; c < 3; ++c) {
          EXPECT_EQ(obs.views[0].rgb[3 * (4 * y + x) + c], expect[x])
              << "pixel (" << x << ", " << y << ") scalar " << scalar;
        }
      }
    }
  }
}

TEST(RendererTest, ViewKLooksTwoPiKOverNToTheLeft) {
  // A box 3 m to the agent's left (-x at yaw 0), at camera height.
  auto scene =
      Build(testing::SceneBuilder().Box({-3.2f, 1.0f, -0.2f}, {-2.8f, 1.5f, 0.2f}).Build());
  Renderer r(*scene, RenderOptions{});
  Rig rig;
  rig.camera.width = rig.camera.height = 33;  // odd: a centre pixel
  Observation obs = r.Render(rig, Pose{{0, 0, 0}, 0});
  EXPECT_NEAR(obs.views[1].DepthAt(16, 16), 2.8, 1e-4);  // view 1: +90 deg, left
  EXPECT_EQ(obs.views[0].DepthAt(16, 16), 0.0f);
  EXPECT_EQ(obs.views[2].DepthAt(16, 16), 0.0f);
  EXPECT_EQ(obs.views[3].DepthAt(16, 16), 0.0f);
  // Turning the agent left by 90 degrees brings it into view 0.
  Observation turned = r.Render(rig, Pose{{0, 0, 0}, M_PI / 2});
  EXPECT_NEAR(turned.views[0].DepthAt(16, 16), 2.8, 1e-4);
}

TEST(RendererTest, BackProjectingDepthReproducesTheGeometry) {
  // Off-centre, turned agent in a cube room: every back-projected pixel
  // must lie on the cube's surface.
  const float a = 2.5f, cx = 0.4f, cz = -0.3f;
  auto scene = Build(CubeRoom(a, cx, cz));
  Renderer r(*scene, RenderOptions{});
  Rig rig;
  rig.camera.width = 40;
  rig.camera.height = 30;
  Pose pose{{-0.5, 0.1, 0.6}, 0.7};
  Observation obs = r.Render(rig, pose);
  int checked = 0;
  for (int k = 0; k < rig.views; ++k) {
    for (int y = 0; y < 30; ++y) {
      for (int x = 0; x < 40; ++x) {
        float d = obs.views[k].DepthAt(x, y);
        ASSERT_GT(d, 0);
        Vec3 p = rig.ToWorld(pose, k, rig.camera.BackProject((x + 0.5) / 40, (y + 0.5) / 30, d));
        double linf = std::max({std::abs(p[0] - cx), std::abs(p[1] - 1.25), std::abs(p[2] - cz)});
        ASSERT_NEAR(linf, a, 2e-4) << k << " " << x << " " << y;
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 4 * 40 * 30);
}

TEST(RendererTest, CameraProjectInvertsBackProject) {
  PinholeCamera cam{640, 480, 79};
  for (double u : {0.01, 0.3, 0.5, 0.97}) {
    for (double v : {0.02, 0.5, 0.8}) {
      auto uv = cam.Project(cam.BackProject(u, v, 2.3));
      ASSERT_TRUE(uv.has_value());
      EXPECT_NEAR((*uv)[0], u, 1e-12);
      EXPECT_NEAR((*uv)[1], v, 1e-12);
    }
  }
  EXPECT_FALSE(cam.Project({0, 0, 1}).has_value());
}

TEST(RendererTest, OutputIsDeterministicAndVertexColoursCount) {
  SceneMesh m = CubeRoom(2.0f);
  m.colors.assign(4 * m.vertex_count(), 0);
  for (size_t v = 0; v < m.vertex_count(); ++v) {
    m.colors[4 * v] = 200;
    m.colors[4 * v + 3] = 255;
  }
  auto scene = Build(m);
  RenderOptions o;
  o.headlight = true;
  o.threads = 2;
  Renderer r(*scene, o);
  Rig rig;
  rig.camera.width = rig.camera.height = 24;
  Observation a = r.Render(rig, Pose{{0.1, 0, 0.2}, 0.3});
  Observation b = r.Render(rig, Pose{{0.1, 0, 0.2}, 0.3});
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(a.views[k].rgb, b.views[k].rgb);
    EXPECT_EQ(a.views[k].depth, b.views[k].depth);
  }
  EXPECT_GT(a.views[0].rgb[0], 60);  // red channel from the vertex colour
  EXPECT_EQ(a.views[0].rgb[1], 0);   // green multiplied away
  EXPECT_EQ(r.TraceOnly(rig, Pose{{0.1, 0, 0.2}, 0.3}), 4 * 24 * 24);
}

TEST(RendererTest, UndecodableTextureIsAnErrorNamingTheScene) {
  testing::SceneBuilder b;
  b.AddTexture({"wall.png", "image/png", std::vector<uint8_t>(100, 7)})
      .AddMaterial({"m", {1, 1, 1, 1}, 0});
  b.Floor(-1, -1, 1, 1, 0, 1);
  auto s = RenderScene::Build(b.Build(), "scene_x");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("scene_x: texture 0 ('wall.png'"), std::string::npos)
      << s.status().message();
}

}  // namespace
}  // namespace agnav::render

namespace agnav::render {
namespace {

TEST(RendererTest, VectorAndScalarShadersAgree) {
  // A textured, tiled wall and floor seen at an angle: both shading paths
  // must give the same image (to rounding) and identical depth.
  std::vector<uint8_t> px(16 * 8 * 3);
  for (size_t i = 0; i < px.size(); ++i) px[i] = static_cast<uint8_t>((i * 37) % 251);
  auto png = EncodePng({16, 8, 3, 8}, px);  // power-of-two sizes
  std::vector<uint8_t> px2(12 * 8 * 3);
  for (size_t i = 0; i < px2.size(); ++i) px2[i] = static_cast<uint8_t>((i * 53) % 241);
  auto png2 = EncodePng({12, 8, 3, 8}, px2);
  testing::SceneBuilder b;
  b.AddTexture({"a", "image/png", *png}).AddTexture({"b", "image/png", *png2});
  b.AddMaterial({"a", {1, 0.8f, 0.6f, 1}, 0})
      .AddMaterial({"b", {1, 1, 1, 1}, 1})
      .AddMaterial({"plain", {0.2f, 0.4f, 0.6f, 1}, -1});
  b.AddMaterial(
      {"white", {1, 1, 1, 1}, 0});  // white base, power-of-two texture: the shortest vector path
  b.Quad({-4, 0, -3}, {8, 0, 0}, {0, 3, 0}, 1)
      .Floor(-4, -3, 4, 3, 0, 2)
      .Box({1, 0, -2}, {2, 1, -1}, 3);
  b.Box({-2, 0, 1}, {-1, 2, 2}, 4);
  const SceneMesh base = b.Build();
  Rig rig;
  rig.camera.width = 61;  // not a multiple of the packet size
  rig.camera.height = 45;
  Pose pose{{0.3, 0, 0.5}, 0.4};
  int differing = 0;
  // Repeats and negative coordinates; at 40 repeats the textures are
  // minified: trilinear between mip levels.
  for (float repeats : {3.3f, 40.0f}) {
    SceneMesh m = base;
    for (float& uv : m.uvs) uv = uv * repeats - 1.1f;
    auto scene = RenderScene::Build(m, "t");
    ASSERT_OK_R(scene);
    for (bool headlight : {false, true}) {
      RenderOptions vec_opts, scalar_opts;
      vec_opts.headlight = scalar_opts.headlight = headlight;
      scalar_opts.scalar_shading = true;
      Renderer vec(**scene, vec_opts), scalar(**scene, scalar_opts);
      EXPECT_FALSE(scalar.UsesVectorShading());
      if (!vec.UsesVectorShading()) GTEST_SKIP() << "no AVX2 on this CPU";
      Observation a = vec.Render(rig, pose), c = scalar.Render(rig, pose);
      for (int k = 0; k < rig.views; ++k) {
        EXPECT_EQ(a.views[k].depth, c.views[k].depth);
        for (size_t i = 0; i < a.views[k].rgb.size(); ++i) {
          ASSERT_NEAR(a.views[k].rgb[i], c.views[k].rgb[i], 1)
              << "view " << k << " byte " << i << " headlight " << headlight;
          differing += a.views[k].rgb[i] != c.views[k].rgb[i];
        }
      }
    }
  }
  EXPECT_LT(differing, 400);  // rounding differences only
}

TEST(RendererTest, MipLevelIsLog2OfTheFootprintsLongerAxis) {
  // MipLevel256 takes rho^2, rho the footprint's longer axis in texels:
  // rho 1 -> level 0, 2 -> 1, 2^2.5 -> 2.5; magnified clamps to 0, grazing
  // to the coarsest.
  EXPECT_EQ(MipLevel256(1.0f, 8), 0);
  EXPECT_EQ(MipLevel256(4.0f, 8), 256);
  EXPECT_EQ(MipLevel256(32.0f, 8), 640);
  EXPECT_EQ(MipLevel256(0.01f, 8), 0);
  EXPECT_EQ(MipLevel256(0.0f, 8), 0);
  EXPECT_EQ(MipLevel256(std::numeric_limits<float>::infinity(), 8), 7 * 256);
  EXPECT_EQ(MipLevel256(std::numeric_limits<float>::quiet_NaN(), 8), 7 * 256);
  EXPECT_EQ(MipLevel256(-std::numeric_limits<float>::quiet_NaN(), 8), 7 * 256);
  EXPECT_EQ(MipLevel256(1e6f, 1), 0);  // one level only
  // Between powers of two of rho^2, linear as llvmpipe's fast log2: 0.5 (e +
  // f - 1) for rho^2 = f 2^e, f in [1, 2); within 0.045 of the exact log2.
  for (double rho = 1.0; rho < 64; rho *= 1.01) {
    int e = 0;
    const double f = 2 * std::frexp(static_cast<float>(rho * rho), &e);
    const double linear = 128 * ((e - 1) + (f - 1));
    const int got = MipLevel256(static_cast<float>(rho * rho), 8);
    EXPECT_NEAR(got, linear, 0.6) << "rho " << rho;
    EXPECT_NEAR(got, 256 * std::log2(rho), 0.045 * 256) << "rho " << rho;
  }
}

// A floor seen from 1.25 m: at the centre column a pixel's footprint is
// across h / s * 2 / W metres and along h / s^2 * 2 / H for a ray s below
// the horizon (closed form), so at T texels a metre the GPU's level is
// log2(T h 2 / (H s^2)) while the footprint's area gives half a level to a
// level less. With a one-texel checker, every level above 0 is uniform grey
// (128): rows where the GPU rule says >= 1.05 must be grey, rows where the
// area's rule was below 0.5 were not.
TEST(RendererTest, GrazingFloorTakesTheLevelOfTheFootprintsLongerAxis) {
  std::vector<uint8_t> px(64 * 64 * 3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      for (int c = 0; c < 3; ++c) px[3 * (64 * y + x) + c] = (x + y) % 2 ? 255 : 0;
  auto png = EncodePng({64, 64, 3, 8}, px);
  testing::SceneBuilder b;
  b.AddTexture({"checker", "image/png", *png}).AddMaterial({"checker", {1, 1, 1, 1}, 0});
  b.Floor(-100, -200, 100, 0, 0, 1);
  SceneMesh m = b.Build();
  for (size_t i = 0; i < m.uvs.size(); i += 2) {
    m.uvs[i] *= 50;  // 200 m over 50 repeats of 64 texels: 16 texels a metre
    m.uvs[i + 1] *= 50;
  }
  auto scene = Build(m);
  const int kSize = 256;
  const double kTexelsPerM = 16, kHeight = 1.25;
  for (bool scalar : {false, true}) {
    RenderOptions o;
    o.scalar_shading = scalar;
    Renderer r(*scene, o);
    Observation obs = r.Render(OneView(kSize, kSize), Pose{{0, 0, 0}, 0});
    int grey_rows = 0, sharp_rows = 0, sharp_n = 0;
    double sharp_sum = 0, sharp_sq = 0;
    for (int y = kSize / 2 + 1; y < kSize; ++y) {
      const double s = (y + 0.5 - kSize / 2.0) / (kSize / 2.0);  // tan of the angle below
      const double lambda = std::log2(kTexelsPerM * kHeight * 2 / (kSize * s * s));
      const double across = kTexelsPerM * kHeight * 2 / (kSize * s);
      const double area_lambda = 0.5 * std::log2(across * std::pow(2, lambda));
      int lo = 255, hi = 0;
      for (int x = kSize / 2 - 8; x < kSize / 2 + 8; ++x) {
        const int v = obs.views[0].rgb[3 * (size_t(y) * kSize + x)];
        lo = std::min(lo, v);
        hi = std::max(hi, v);
        if (lambda < -0.5) {
          sharp_sum += v;
          sharp_sq += double(v) * v;
          sharp_n++;
        }
      }
      if (lambda >= 1.05 && area_lambda < 0.5) {
        ++grey_rows;
        EXPECT_GE(lo, 127) << "row " << y << " lambda " << lambda << " scalar " << scalar;
        EXPECT_LE(hi, 129) << "row " << y << " lambda " << lambda << " scalar " << scalar;
      }
      sharp_rows += lambda < -0.5;
    }
    EXPECT_GT(grey_rows, 3);
    EXPECT_GT(sharp_rows, 20);
    // Magnified, the checker stays a checker (bilinear at every phase: a
    // wide spread about 128), where grey would have none.
    const double mean = sharp_sum / sharp_n;
    EXPECT_GT(std::sqrt(sharp_sq / sharp_n - mean * mean), 30) << "scalar " << scalar;
  }
}

// Regression: filter weights and sums were truncated, so filtered texels
// came out up to a level darker. A checker of 127 and 128, magnified 4 x
// (pixel centres at 1/8, 3/8, 5/8, 7/8 of a texel: bilinear values
// symmetric about 127.5, none exactly halfway) keeps its mean, 127.5;
// truncating gave 127 everywhere.
TEST(RendererTest, FilteringKeepsAMidGreyTexturesMean) {
  std::vector<uint8_t> px(16 * 16 * 3);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x)
      for (int c = 0; c < 3; ++c) px[3 * (16 * y + x) + c] = (x + y) % 2 ? 128 : 127;
  auto png = EncodePng({16, 16, 3, 8}, px);
  testing::SceneBuilder b;
  b.AddTexture({"grey", "image/png", *png}).AddMaterial({"grey", {1, 1, 1, 1}, 0});
  b.Quad({-1, 0.25f, -1}, {2, 0, 0}, {0, 2, 0}, 1);
  auto scene = Build(b.Build());
  for (bool scalar : {false, true}) {
    RenderOptions o;
    o.scalar_shading = scalar;
    Renderer r(*scene, o);
    Observation obs = r.Render(OneView(64, 64), Pose{{0, 0, 0}, 0});
    double sum = 0;
    for (uint8_t v : obs.views[0].rgb) sum += v;
    EXPECT_NEAR(sum / obs.views[0].rgb.size(), 127.5, 0.02) << "scalar " << scalar;
  }
}

// habitat-sim culls back faces (Renderer.cpp: face culling on, GL's
// counter-clockwise front faces): a quad wound clockwise as seen from the
// camera is not drawn, and what is behind it is. Pins Embree's winding: a
// counter-clockwise quad is drawn.
TEST(RendererTest, BackFacesAreCulledAsHabitatCullsThem) {
  testing::SceneBuilder b;
  b.AddMaterial({"red", {1, 0, 0, 1}, -1}).AddMaterial({"green", {0, 1, 0, 1}, -1});
  b.Quad({-4, -2, -3}, {8, 0, 0}, {0, 6, 0}, 1);        // far wall, facing the camera (+z)
  b.Quad({0.5f, -0.5f, -1}, {-1, 0, 0}, {0, 1, 0}, 2);  // near quad, facing away (-z)
  auto scene = Build(b.Build());
  for (bool scalar : {false, true}) {
    RenderOptions culled, both;
    culled.scalar_shading = both.scalar_shading = scalar;
    both.cull_back_faces = false;
    Renderer rc(*scene, culled), rb(*scene, both);
    const Observation oc = rc.Render(OneView(33, 33), Pose{{0, -1.25, 0}, 0});
    const Observation ob = rb.Render(OneView(33, 33), Pose{{0, -1.25, 0}, 0});
    const size_t centre = 16 * 33 + 16;
    EXPECT_NEAR(oc.views[0].depth[centre], 3.0f, 1e-4) << "scalar " << scalar;
    EXPECT_EQ(oc.views[0].rgb[3 * centre], 255);  // the red wall behind
    EXPECT_NEAR(ob.views[0].depth[centre], 1.0f, 1e-4);
    EXPECT_EQ(ob.views[0].rgb[3 * centre + 1], 255);  // the green quad's back
  }
  // Turned around, the near quad faces the camera and is drawn.
  testing::SceneBuilder front;
  front.AddMaterial({"green", {0, 1, 0, 1}, -1});
  front.Quad({-0.5f, -0.5f, -1}, {1, 0, 0}, {0, 1, 0}, 1);
  auto scene2 = Build(front.Build());
  Renderer r2(*scene2, RenderOptions{});
  const Observation o2 = r2.Render(OneView(33, 33), Pose{{0, -1.25, 0}, 0});
  EXPECT_NEAR(o2.views[0].depth[16 * 33 + 16], 1.0f, 1e-4);
  EXPECT_TRUE(r2.Render(OneView(33, 33), Pose{{0, -1.25, -2}, M_PI}).views[0].depth[16 * 33 + 16] ==
              0.0f);  // from behind: culled, nothing else there
}

TEST(RendererTest, MinifiedStripesFilterToTheirMeanInBothShaders) {
  // 64 x 64 texels of 4-wide black and white stripes on the 2 m wall at 1 m
  // that fills a 90 degree view of 8 x 8 pixels: a pixel covers 8 x 8
  // texels (0.25 m x 0.25 m at 32 texels a metre), level 3 exactly, where
  // every texel is the rounded mean (0 + 255 + 0 + 255 + 2) >> 2 = 128 of
  // level 2's 1-wide stripes. Without mipmaps the pixel centres, shifted a
  // quarter pixel, would land on the stripes: 0 or 255.
  std::vector<uint8_t> px(64 * 64 * 3);
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      for (int c = 0; c < 3; ++c) px[3 * (64 * y + x) + c] = (x / 4) % 2 ? 255 : 0;
    }
  }
  auto png = EncodePng({64, 64, 3, 8}, px);
  testing::SceneBuilder b;
  b.AddTexture({"stripes", "image/png", *png}).AddMaterial({"stripes", {1, 1, 1, 1}, 0});
  b.Quad({-1, 0.25f, -1}, {2, 0, 0}, {0, 2, 0}, 1);
  SceneMesh m = b.Build();
  for (size_t i = 0; i < m.uvs.size(); i += 2) m.uvs[i] += 2.0f / 64;  // a quarter pixel
  auto scene = Build(m);
  for (bool scalar : {false, true}) {
    RenderOptions o;
    o.scalar_shading = scalar;
    Renderer r(*scene, o);
    Observation obs = r.Render(OneView(8, 8), Pose{{0, 0, 0}, 0});
    for (size_t i = 0; i < obs.views[0].rgb.size(); ++i) {
      ASSERT_EQ(obs.views[0].rgb[i], 128) << "byte " << i << " scalar " << scalar;
    }
  }
  // The same wall at 32 x 32 pixels: a pixel covers 2 x 2 texels, level 1,
  // whose stripes are 2 texels wide, and the shifted pixel centres fall on
  // its texel centres: pure black and white, as many of each.
  for (bool scalar : {false, true}) {
    RenderOptions o;
    o.scalar_shading = scalar;
    Renderer r(*scene, o);
    Observation obs = r.Render(OneView(32, 32), Pose{{0, 0, 0}, 0});
    int black = 0, white = 0;
    for (uint8_t v : obs.views[0].rgb) {
      black += v == 0;
      white += v == 255;
    }
    EXPECT_EQ(black + white, 32 * 32 * 3) << "scalar " << scalar;
    EXPECT_EQ(black, white) << "scalar " << scalar;
  }
}

// Regression: RenderInto promised no allocation but built its rays in a
// vector (and its tile loop in a std::function) on every call.
TEST(RendererTest, RenderIntoAllocatesNothingWhenTheRigIsUnchanged) {
  auto scene = Build(CubeRoom(3.0f));
  RenderOptions options;
  options.threads = 2;
  Renderer r(*scene, options);
  Rig rig;  // 4 views
  rig.camera.width = 64;
  rig.camera.height = 48;
  Observation obs;
  r.RenderInto(rig, Pose{{0, 0, 0}, 0}, &obs);  // sizes the buffers, starts the pool threads
  r.RenderInto(rig, Pose{{0.5, 0, 0}, 0.3}, &obs);
  g_allocations = 0;
  g_count_allocations = true;
  for (int i = 0; i < 5; ++i) r.RenderInto(rig, Pose{{0.1 * i, 0, 0}, 0.2 * i}, &obs);
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_GT(obs.views[3].DepthAt(32, 24), 0.0f);
}

TEST(RigTest, OptionsRoundTripAndNameConfigKeys) {
  auto root = ParseYaml("sim: {views: 12, width: 320, height: 240, hfov_deg: 79}\n", "run.yaml");
  ASSERT_OK_R(root);
  ConfigReader top(*root, "run.yaml");
  auto sim = top.Child("sim");
  ASSERT_OK_R(sim);
  auto rig = Rig::FromConfig(&*sim);
  ASSERT_OK_R(rig);
  EXPECT_EQ(rig->views, 12);
  EXPECT_EQ(rig->camera.height, 240);
  EXPECT_EQ(rig->ToJson(), Json::parse(R"({"views": 12, "width": 320, "height": 240,
                                           "hfov_deg": 79.0, "camera_height_m": 1.25})"));
  auto bad_root = ParseYaml("sim: {views: 40}\n", "run.yaml");
  ConfigReader bad_top(*bad_root, "run.yaml");
  auto bad_sim = bad_top.Child("sim");
  auto bad = Rig::FromConfig(&*bad_sim);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("run.yaml: sim.views must be in [1, 36]"),
            std::string::npos)
      << bad.status().message();
  RenderOptions o;
  o.max_depth_m = -1;
  EXPECT_NE(o.Validate().message().find("max_depth_m"), std::string::npos);
}

}  // namespace
}  // namespace agnav::render
