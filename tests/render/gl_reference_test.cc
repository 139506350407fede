// agnav's views against the GL reference (gl_reference.h: habitat-sim
// 0.1.7's conventions on Mesa's software OpenGL), on real meshes from
// shared/data, a synthetic apartment, and scenes made here with back faces
// in view, textures at grazing angles and every sampler habitat honours.
//
// Compared per scene and rig over 8 poses, on the interior pixels (the
// reference's 3 x 3 neighbourhood shows one material on one smooth surface):
// edge pixels are sampling noise (GL's fill rule against Embree's hit test),
// not defects. Set AGNAV_GLREF_OUT=DIR to get each scene's worst view as a
// montage (reference | agnav | difference x 8), the figures as a table, and
// the scenes made here as files.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>

#include "base/file.h"
#include "base/png.h"
#include "ingest/glb_writer.h"
#include "ingest/scene_import.h"
#include "ingest/synth_apartment.h"
#include "render/renderer.h"
#include "tests/render/gl_reference.h"
#include "tests/test_util.h"

namespace agnav::render {
namespace {

#define CHECK_OK_FILE(expr)                              \
  do {                                                   \
    const Status agnav_st_ = (expr);                     \
    EXPECT_TRUE(agnav_st_.ok()) << agnav_st_.ToString(); \
  } while (0)

using ingest::GlbMaterial;
using ingest::GlbPrimitive;
using ingest::GlbScene;

struct CameraPose {
  double x, y, z;  // the camera, metres
  double yaw_deg;
};

struct SceneCase {
  std::string name;
  std::string file;
  std::string up = "y";
  std::vector<CameraPose> poses;
  UntexturedRule untextured = UntexturedRule::kBase;
};

struct RigCase {
  std::string name;
  int width, height;
};
const RigCase kRigs[] = {
    {"harness 512^2", 512, 512}, {"VLN-CE rgb 224^2", 224, 224}, {"VLN-CE depth 256^2", 256, 256}};

// Sums over the interior pixels of a set of views.
struct Tally {
  double sq_err = 0, err = 0;  // RGB, over channels
  int64_t channels = 0;
  int64_t depth_pixels = 0, depth_bad = 0;
  double Psnr() const {
    return sq_err == 0 ? 99.0 : 10 * std::log10(255.0 * 255.0 * channels / sq_err);
  }
  double Bias() const { return channels ? err / channels : 0; }
  double DepthBadFraction() const { return depth_pixels ? double(depth_bad) / depth_pixels : 0; }
  void Add(const Tally& o) {
    sq_err += o.sq_err, err += o.err, channels += o.channels;
    depth_pixels += o.depth_pixels, depth_bad += o.depth_bad;
  }
};

// A pixel whose 3 x 3 neighbourhood in the reference lies on one smooth
// surface: no depth step or crease (second differences small), and for RGB
// one material. Border pixels are left out.
bool Smooth(const glref::Image& r, int x, int y) {
  const int w = r.width;
  auto d = [&](int xx, int yy) { return r.depth[size_t(yy) * w + xx]; };
  const float c = d(x, y);
  const float tol = 0.01f * c + 0.005f;
  if (c == 0) {  // nothing drawn: neighbours must be empty too
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (d(x + dx, y + dy) != 0) return false;
    return true;
  }
  return std::abs(d(x - 1, y) + d(x + 1, y) - 2 * c) <= tol &&
         std::abs(d(x, y - 1) + d(x, y + 1) - 2 * c) <= tol && d(x - 1, y) > 0 && d(x + 1, y) > 0 &&
         d(x, y - 1) > 0 && d(x, y + 1) > 0;
}

bool OneMaterial(const glref::Image& r, int x, int y) {
  const int32_t m = r.material[size_t(y) * r.width + x];
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx)
      if (r.material[size_t(y + dy) * r.width + x + dx] != m) return false;
  return m != 0;
}

Tally Compare(const glref::Image& ref, const View& v) {
  Tally t;
  for (int y = 1; y + 1 < v.height; ++y) {
    for (int x = 1; x + 1 < v.width; ++x) {
      if (!Smooth(ref, x, y)) continue;
      const size_t p = size_t(y) * v.width + x;
      t.depth_pixels++;
      t.depth_bad += std::abs(v.depth[p] - ref.depth[p]) > 0.05f;
      if (!OneMaterial(ref, x, y)) continue;
      for (int c = 0; c < 3; ++c) {
        const double e = double(v.rgb[3 * p + c]) - double(ref.rgb[3 * p + c]);
        t.sq_err += e * e;
        t.err += e;
        t.channels++;
      }
    }
  }
  return t;
}

// reference | agnav | |difference| x 8, side by side, as a PNG.
void WriteMontage(const std::string& path, const glref::Image& ref, const View& v) {
  const int w = v.width, h = v.height;
  std::vector<uint8_t> px(size_t(3 * w) * h * 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const size_t p = size_t(y) * w + x;
      for (int c = 0; c < 3; ++c) {
        const int a = ref.rgb[3 * p + c], b = v.rgb[3 * p + c];
        px[3 * (size_t(y) * 3 * w + x) + c] = static_cast<uint8_t>(a);
        px[3 * (size_t(y) * 3 * w + w + x) + c] = static_cast<uint8_t>(b);
        px[3 * (size_t(y) * 3 * w + 2 * w + x) + c] =
            static_cast<uint8_t>(std::min(255, 8 * std::abs(a - b)));
      }
    }
  }
  auto png = EncodePng({3 * w, h, 3, 8}, px);
  ASSERT_TRUE(png.ok());
  ASSERT_OK(WriteFileAtomic(path, std::string(png->begin(), png->end())));
}

struct SceneResult {
  Tally total[std::size(kRigs)];
  double worst_psnr = 1e9;
  std::string worst;
};

// Renders every pose of `sc` at every rig with agnav and the reference.
SceneResult RunScene(const SceneCase& sc, const RenderOptions& options) {
  SceneResult result;
  ingest::SceneImportOptions import;
  import.up = sc.up;
  ingest::SceneImportReport report;
  auto mesh = ingest::ImportScene({sc.file}, import, &report);
  EXPECT_TRUE(mesh.ok()) << mesh.status().ToString();
  if (!mesh.ok()) return result;
  auto scene = RenderScene::Build(*mesh, sc.name);
  EXPECT_TRUE(scene.ok()) << scene.status().ToString();
  if (!scene.ok()) return result;
  glref::Options ro;
  ro.up = sc.up;
  ro.untextured_ambient = sc.untextured == UntexturedRule::kHabitat;
  std::string error;
  auto reference = glref::Reference::Load(sc.file, ro, &error);
  EXPECT_NE(reference, nullptr) << error;
  if (!reference) return result;
  RenderOptions o = options;
  o.untextured = sc.untextured;
  Renderer renderer(**scene, o);
  const char* out_dir = std::getenv("AGNAV_GLREF_OUT");
  for (size_t r = 0; r < std::size(kRigs); ++r) {
    Rig rig;
    rig.views = 1;
    rig.camera.width = kRigs[r].width;
    rig.camera.height = kRigs[r].height;
    for (size_t k = 0; k < sc.poses.size(); ++k) {
      const CameraPose& cp = sc.poses[k];
      const double yaw = cp.yaw_deg * M_PI / 180;
      Observation obs = renderer.Render(rig, Pose{{cp.x, cp.y - rig.camera_height_m, cp.z}, yaw});
      glref::Camera cam;
      cam.width = rig.camera.width;
      cam.height = rig.camera.height;
      cam.hfov_deg = rig.camera.hfov_deg;
      cam.position[0] = cp.x, cam.position[1] = cp.y, cam.position[2] = cp.z;
      cam.yaw = yaw;
      glref::Image ref = reference->Render(cam, o.max_depth_m);
      const Tally t = Compare(ref, obs.views[0]);
      result.total[r].Add(t);
      if (t.channels > 0 && t.Psnr() < result.worst_psnr) {
        result.worst_psnr = t.Psnr();
        result.worst = kRigs[r].name + std::string(", pose ") + std::to_string(k);
        if (out_dir) {
          WriteMontage(std::string(out_dir) + "/" + sc.name + "_worst.png", ref, obs.views[0]);
        }
      }
    }
  }
  return result;
}

void CheckAndPrint(const SceneCase& sc, const SceneResult& r) {
  for (size_t k = 0; k < std::size(kRigs); ++k) {
    const Tally& t = r.total[k];
    std::printf("%-24s %-20s interior PSNR %6.2f dB  bias %+6.3f  depth > 5 cm %.4f%%  (%lld px)\n",
                sc.name.c_str(), kRigs[k].name.c_str(), t.Psnr(), t.Bias(),
                100 * t.DepthBadFraction(), static_cast<long long>(t.channels / 3));
    EXPECT_GT(t.channels, 0) << sc.name << " " << kRigs[k].name << ": no interior pixels";
    EXPECT_GE(t.Psnr(), 50.0) << sc.name << " " << kRigs[k].name;
    EXPECT_LE(std::abs(t.Bias()), 0.25) << sc.name << " " << kRigs[k].name;
    EXPECT_LE(t.DepthBadFraction(), 0.0005) << sc.name << " " << kRigs[k].name;
  }
  std::printf("%-24s worst view: %s (%.2f dB)\n", sc.name.c_str(), r.worst.c_str(), r.worst_psnr);
  if (const char* out = std::getenv("AGNAV_GLREF_OUT")) {
    std::ofstream f(std::string(out) + "/figures.txt", std::ios::app);
    for (size_t k = 0; k < std::size(kRigs); ++k) {
      const Tally& t = r.total[k];
      f << sc.name << " | " << kRigs[k].name << " | " << t.Psnr() << " | " << t.Bias() << " | "
        << 100 * t.DepthBadFraction() << "\n";
    }
  }
}

// --- Scenes made here ---

std::vector<uint8_t> Png(int w, int h, const std::function<std::array<uint8_t, 3>(int, int)>& f) {
  std::vector<uint8_t> px(size_t(w) * h * 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      auto c = f(x, y);
      for (int k = 0; k < 3; ++k) px[3 * (size_t(y) * w + x) + k] = c[k];
    }
  return *EncodePng({w, h, 3, 8}, px);
}

// Tiles with a gradient and fine lines: content at every mip level.
std::vector<uint8_t> DetailTexture(int n, int seed) {
  return Png(n, n, [=](int x, int y) -> std::array<uint8_t, 3> {
    const bool cell = ((x / 8) + (y / 8) + seed) % 2;
    const bool line = x % 32 == 0 || y % 32 == 0;
    uint8_t r = static_cast<uint8_t>(line ? 20 : cell ? 200 : 60 + (x * 3 + seed * 40) % 90);
    uint8_t g = static_cast<uint8_t>(line ? 20 : cell ? 180 - y % 64 : 90 + y % 100);
    uint8_t b = static_cast<uint8_t>(line ? 40 : cell ? 90 + (x + y) % 60 : 150);
    return {r, g, b};
  });
}

// A quad p0, p0 + du, p0 + du + dv, p0 + dv (front face du x dv), UVs up to (su, sv).
void AddQuad(GlbScene* s, int material, std::array<float, 3> p0, std::array<float, 3> du,
             std::array<float, 3> dv, float su, float sv) {
  GlbPrimitive q;
  q.material = material;
  const float c[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (const auto& k : c) {
    for (int i = 0; i < 3; ++i) q.positions.push_back(p0[i] + k[0] * du[i] + k[1] * dv[i]);
    const float n[3] = {du[1] * dv[2] - du[2] * dv[1], du[2] * dv[0] - du[0] * dv[2],
                        du[0] * dv[1] - du[1] * dv[0]};
    const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (float x : n) q.normals.push_back(x / len);
    q.uvs.push_back(k[0] * su);
    q.uvs.push_back(k[1] * sv);
  }
  q.indices = {0, 1, 2, 0, 2, 3};
  s->primitives.push_back(std::move(q));
}

// Back faces in view, a floor textured to the horizon (grazing angles), and
// the samplers habitat honours: clamp, mirrored repeat, nearest filters.
std::string WriteHardScene(const std::string& dir) {
  GlbScene s;
  s.png_images = {DetailTexture(256, 0), DetailTexture(128, 1), DetailTexture(64, 2)};
  GlbMaterial floor{"floor", {1, 1, 1, 1}, 0};
  GlbMaterial wall{"wall", {1, 1, 1, 1}, 1};
  GlbMaterial clamp{"clamp", {1, 1, 1, 1}, 2};
  clamp.wrap_s = clamp.wrap_t = 33071;  // CLAMP_TO_EDGE
  GlbMaterial mirror{"mirror", {1, 1, 1, 1}, 1};
  mirror.wrap_s = mirror.wrap_t = 33648;  // MIRRORED_REPEAT
  GlbMaterial nearest{"nearest", {1, 1, 1, 1}, 2};
  nearest.mag_filter = 9728;  // NEAREST
  nearest.min_filter = 9984;  // NEAREST_MIPMAP_NEAREST
  GlbMaterial plain{"plain", {0.8f, 0.3f, 0.2f, 1}, -1};
  s.materials = {floor, wall, clamp, mirror, nearest, plain};
  AddQuad(&s, 0, {-30, 0, 30}, {60, 0, 0}, {0, 0, -60}, 30, 30);  // floor, facing up
  AddQuad(&s, 1, {-4, 0, -6}, {8, 0, 0}, {0, 3, 0}, 4, 1.5f);     // back wall, facing +z
  AddQuad(&s, 5, {1, 0, -3}, {-2, 0, 0}, {0, 2, 0}, 1, 1);        // one-sided, seen from behind
  AddQuad(&s, 2, {-4, 0, 2}, {0, 0, -6}, {0, 3, 0}, 1.5f, 1.5f);  // left wall (+x), clamped
  AddQuad(&s, 3, {4, 0, -6}, {0, 0, 8}, {0, 3, 0}, 3, 1.2f);      // right wall (-x), mirrored
  AddQuad(&s, 4, {4, 0, 4}, {-8, 0, 0}, {0, 3, 0}, 6, 2.5f);      // behind (-z), nearest
  const std::string path = dir + "/hard.glb";
  auto bytes = ingest::WriteGlb(s);
  CHECK_OK_FILE(WriteFileAtomic(path, std::string(bytes.begin(), bytes.end())));
  return path;
}

// A textured OBJ room (habitat clamps OBJ textures) with an ambient colour
// on its untextured material.
std::string WriteObjRoom(const std::string& dir) {
  auto png = DetailTexture(128, 3);
  CHECK_OK_FILE(WriteFileAtomic(dir + "/room.png", std::string(png.begin(), png.end())));
  CHECK_OK_FILE(WriteFileAtomic(dir + "/room.mtl",
                                "newmtl walls\nKa 1 1 1\nKd 1 1 1\nmap_Kd room.png\n"
                                "newmtl box\nKa 0.2 0.5 0.3\nKd 0.9 0.6 0.1\n"));
  std::string obj = "mtllib room.mtl\n";
  // The room, faces inward: x, z in [-3, 3], y in [0, 2.5]; UVs to 1.5 (clamped).
  obj +=
      "v -3 0 -3\nv 3 0 -3\nv 3 0 3\nv -3 0 3\nv -3 2.5 -3\nv 3 2.5 -3\nv 3 2.5 3\nv -3 2.5 3\n"
      "vt 0 0\nvt 1.5 0\nvt 1.5 1.5\nvt 0 1.5\n"
      "usemtl walls\n"
      "f 1/1 4/2 3/3 2/4\n"   // floor, facing up
      "f 5/1 6/2 7/3 8/4\n"   // ceiling, facing down
      "f 1/1 2/2 6/3 5/4\n"   // z = -3, facing +z
      "f 3/1 4/2 8/3 7/4\n"   // z = +3, facing -z
      "f 4/1 1/2 5/3 8/4\n"   // x = -3, facing +x
      "f 2/1 3/2 7/3 6/4\n";  // x = +3, facing -x
  // A box on the floor, faces outward, untextured.
  obj +=
      "v 0.5 0 -1.5\nv 1.5 0 -1.5\nv 1.5 0 -0.5\nv 0.5 0 -0.5\n"
      "v 0.5 0.8 -1.5\nv 1.5 0.8 -1.5\nv 1.5 0.8 -0.5\nv 0.5 0.8 -0.5\n"
      "usemtl box\n"
      "f 13 14 15 16\nf 9 10 14 13\nf 11 12 16 15\nf 12 9 13 16\nf 10 11 15 14\n";
  CHECK_OK_FILE(WriteFileAtomic(dir + "/room.obj", obj));
  return dir + "/room.obj";
}

std::string WriteApartment(const std::string& dir, std::vector<CameraPose>* poses) {
  auto apt = ingest::GenerateApartment(7, ingest::ApartmentOptions{});
  EXPECT_TRUE(apt.ok());
  auto bytes = ingest::WriteGlb(apt->glb);
  const std::string path = dir + "/apartment.glb";
  CHECK_OK_FILE(WriteFileAtomic(path, std::string(bytes.begin(), bytes.end())));
  for (int r = 0; r < 2; ++r) {
    const ingest::SynthRoom& room = apt->rooms[r];
    const double x = (room.min[0] + room.max[0]) / 2, z = (room.min[1] + room.max[1]) / 2;
    for (int k = 0; k < 4; ++k) poses->push_back({x + 0.3, 1.25, z - 0.2, 90.0 * k + 15});
  }
  return path;
}

const std::vector<CameraPose> kAround = {{0, 1.25, 0, 0},   {0, 1.25, 0, 90},  {0, 1.25, 0, 180},
                                         {0, 1.25, 0, -90}, {1.5, 0.6, 1, 20}, {-2, 2.0, 2, -30},
                                         {0.2, 0.3, -1, 5}, {2, 1.25, -2, 135}};

std::vector<SceneCase> Scenes(const std::string& dir) {
  std::vector<SceneCase> out;
  out.push_back({"simple_room",
                 testing::SharedData("scenes/habitat_simple_room/simple_room.glb"),
                 "z",
                 {{0, 1.25, 0, 0},
                  {0, 1.25, 0, 90},
                  {2, 1.25, 2, 200},
                  {-3, 1.25, 3, -40},
                  {3, 1.0, -3, 130},
                  {-4, 1.6, -4, 45},
                  {1, 1.25, -1, 270},
                  {-1, 0.5, 4, 10}}});
  out.push_back({"stage_floor1",
                 testing::SharedData("scenes/habitat_stage_floor1/stage_floor1.glb"),
                 "y",
                 {{0, 2.3, 0, 0},
                  {0, 2.3, 0, 90},
                  {3, 2.3, 3, 200},
                  {-5, 2.5, 4, -40},
                  {6, 2.0, -6, 130},
                  {-7, 2.6, -7, 45},
                  {2, 1.8, -1, 270},
                  {-1, 2.2, 6, 10}}});
  out.push_back({"redwood_frag_115",
                 testing::SharedData("scenes/redwood_apartment_frag_115/frag_115.ply"),
                 "y",
                 {{1.7, 1.86, 3.5, 0},
                  {4.0, 1.86, 1.1, 90},
                  {-0.6, 1.86, 1.1, -90},
                  {1.7, 1.86, -1.3, 180},
                  {1.7, 2.5, 2.8, 10},
                  {2.9, 1.5, 2.9, 45},
                  {0.5, 1.2, -0.4, 225},
                  {1.7, 1.86, 1.1, 30}}});
  std::vector<CameraPose> apt_poses;
  std::string apt = WriteApartment(dir, &apt_poses);
  out.push_back({"synthetic_apartment", apt, "y", apt_poses});
  out.push_back({"hard_glb", WriteHardScene(dir), "y", kAround});
  out.push_back({"textured_obj_room",
                 WriteObjRoom(dir),
                 "y",
                 {{0, 1.25, 0, 0},
                  {0, 1.25, 0, 90},
                  {0, 1.25, 0, 180},
                  {0, 1.25, 0, -90},
                  {2, 0.4, 2, 30},
                  {-2, 2.2, 2, -45},
                  {0, 1.25, 2.5, 10},
                  {2.5, 1.25, -2.5, 135}}});
  return out;
}

// Regression: textures always repeated. habitat-sim clamps an OBJ's
// textures to the edge (Magnum's Assimp importer's default): a red | blue
// texture with u running to 1.5 across a wall is blue from u = 1 on, where
// repeating it brought red back.
TEST(RendererSamplerTest, ObjTextureIsClampedAtUvOnePointFive) {
  testing::TempDir dir;
  const std::vector<uint8_t> px = {255, 0, 0, 0, 0, 255};
  auto png = EncodePng({2, 1, 3, 8}, px);
  ASSERT_OK(WriteFileAtomic(dir / "rb.png", *png));
  ASSERT_OK(WriteFileAtomic(dir / "wall.mtl", "newmtl wall\nKd 1 1 1\nmap_Kd rb.png\n"));
  ASSERT_OK(
      WriteFileAtomic(dir / "wall.obj",
                      "mtllib wall.mtl\nv -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\n"
                      "vt 0 0\nvt 1.5 0\nvt 1.5 1\nvt 0 1\nusemtl wall\nf 1/1 2/2 3/3 4/4\n"));
  ingest::SceneImportReport report;
  auto mesh = ingest::ImportScene({dir / "wall.obj"}, ingest::SceneImportOptions{}, &report);
  ASSERT_OK_R(mesh);
  auto scene = RenderScene::Build(*mesh, "wall");
  ASSERT_OK_R(scene);
  Rig rig;
  rig.views = 1;
  rig.camera.width = rig.camera.height = 6;
  for (bool scalar : {false, true}) {
    RenderOptions o;
    o.scalar_shading = scalar;
    Renderer r(**scene, o);
    const Observation obs = r.Render(rig, Pose{{0, -rig.camera_height_m, 0}, 0});
    for (int y = 0; y < 6; ++y) {
      for (int x = 4; x < 6; ++x) {  // u = 1.125 and 1.375
        const uint8_t* c = &obs.views[0].rgb[3 * (6 * y + x)];
        EXPECT_EQ(c[0], 0) << "pixel (" << x << ", " << y << ") scalar " << scalar;
        EXPECT_EQ(c[2], 255) << "pixel (" << x << ", " << y << ") scalar " << scalar;
      }
      EXPECT_EQ(obs.views[0].rgb[3 * (6 * y)], 255);  // u = 0.125: red
    }
  }
}

// Where the scenes made here are written: AGNAV_GLREF_OUT when set (to
// look at them, or render them elsewhere), else a scratch directory.
std::string SceneDir(const testing::TempDir& scratch) {
  const char* out = std::getenv("AGNAV_GLREF_OUT");
  return out ? out : scratch.path();
}

TEST(GlReferenceTest, AgnavMatchesTheGlReferenceOnEveryScene) {
  testing::TempDir dir;
  for (const SceneCase& sc : Scenes(SceneDir(dir))) {
    SCOPED_TRACE(sc.name);
    CheckAndPrint(sc, RunScene(sc, RenderOptions{}));
  }
}

TEST(GlReferenceTest, ThePortableShaderMatchesToo) {
  testing::TempDir dir;
  RenderOptions o;
  o.scalar_shading = true;
  for (const SceneCase& sc : Scenes(dir.path())) {
    if (sc.name != "hard_glb" && sc.name != "synthetic_apartment") continue;
    SCOPED_TRACE(sc.name + " (portable shader)");
    CheckAndPrint(sc, RunScene(sc, o));
  }
}

TEST(GlReferenceTest, HabitatsUntexturedRuleMatches) {
  testing::TempDir dir;
  for (SceneCase sc : Scenes(SceneDir(dir))) {
    if (sc.name != "simple_room" && sc.name != "textured_obj_room") continue;
    sc.untextured = UntexturedRule::kHabitat;
    sc.name += "_habitat_untextured";
    SCOPED_TRACE(sc.name);
    CheckAndPrint(sc, RunScene(sc, RenderOptions{}));
  }
}

}  // namespace
}  // namespace agnav::render
