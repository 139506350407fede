#include "ingest/scene_import.h"

#include <cmath>
#include <map>
#include <set>

#include "base/file.h"
#include "base/png.h"
#include "ingest/glb_writer.h"
#include "tests/test_util.h"

namespace agnav::ingest {
namespace {

Result<SceneMesh> Import(const std::string& path, const std::string& up = "y",
                         SceneImportReport* report = nullptr) {
  SceneImportOptions o;
  o.up = up;
  return ImportScene({path}, o, report);
}

TEST(SceneImportTest, SimpleRoomZUpBecomesYUp) {
  auto m = Import(testing::SharedData("scenes/habitat_simple_room/simple_room.glb"), "z");
  ASSERT_OK_R(m);
  // 7 glTF meshes of 12 triangles, each placed by its own node: 84 triangles
  // in the world. (`assimp info` prints 48 because its preset runs
  // FindInstances, folding the five identical cube meshes into one.)
  EXPECT_EQ(m->triangle_count(), 84u);
  EXPECT_EQ(m->meta.degenerate_dropped, 0u);
  // Floor at y ~ 0, walls up to ~2.15 m: the Z-up file now stands on +Y.
  EXPECT_NEAR(m->meta.bounds_min[1], -0.06, 0.01);
  EXPECT_NEAR(m->meta.bounds_max[1], 2.15, 0.01);
  EXPECT_NEAR(m->meta.bounds_min[0], -5.25, 0.01);
  EXPECT_NEAR(m->meta.bounds_max[0], 5.28, 0.01);
  // (x, y, z)_yup = (x, z, -y)_zup: file y in [-5.40, 5.45] becomes z in [-5.45, 5.40].
  EXPECT_NEAR(m->meta.bounds_min[2], -5.45, 0.01);
  EXPECT_NEAR(m->meta.bounds_max[2], 5.40, 0.01);
  EXPECT_EQ(m->meta.up_axis, "z");
  EXPECT_TRUE(m->textures.empty());
}

TEST(SceneImportTest, SimpleRoomKeepsEveryInstancedTableLeg) {
  // Four leg meshes share one index accessor; node transforms place them at
  // four (x, z) corners. Each must appear at its own place.
  auto m = Import(testing::SharedData("scenes/habitat_simple_room/simple_room.glb"), "z");
  ASSERT_OK_R(m);
  std::set<std::pair<long, long>> leg_centres;
  for (size_t t = 0; t < m->triangle_count(); t += 12) {
    double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9};
    for (int k = 0; k < 36; ++k) {
      uint32_t v = m->indices[3 * t + k];
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min<double>(lo[a], m->positions[3 * v + a]);
        hi[a] = std::max<double>(hi[a], m->positions[3 * v + a]);
      }
    }
    bool is_leg = hi[0] - lo[0] < 0.2 && hi[2] - lo[2] < 0.2 && hi[1] - lo[1] > 0.9;
    if (is_leg) leg_centres.insert({std::lround(hi[0] + lo[0]), std::lround(hi[2] + lo[2])});
  }
  EXPECT_EQ(leg_centres.size(), 4u);
}

TEST(SceneImportTest, StageFloorIsAlreadyYUp) {
  auto m = Import(testing::SharedData("scenes/habitat_stage_floor1/stage_floor1.glb"), "y");
  ASSERT_OK_R(m);
  EXPECT_EQ(m->triangle_count(), 2048u);
  EXPECT_NEAR(m->meta.bounds_min[1], -0.79, 0.01);
  EXPECT_NEAR(m->meta.bounds_max[1], 1.08, 0.01);
  EXPECT_NEAR(m->meta.bounds_min[0], -10.0, 0.01);
  EXPECT_NEAR(m->meta.bounds_max[2], 10.0, 0.01);
}

TEST(SceneImportTest, PlyScanKeepsVertexColours) {
  auto m = Import(testing::SharedData("scenes/redwood_apartment_frag_115/frag_115.ply"));
  ASSERT_OK_R(m);
  EXPECT_EQ(m->triangle_count(), 127229u);
  EXPECT_EQ(m->vertex_count(), 64365u);
  ASSERT_EQ(m->colors.size(), 4 * m->vertex_count());
  double mean[3] = {0, 0, 0};
  for (size_t v = 0; v < m->vertex_count(); ++v) {
    for (int k = 0; k < 3; ++k) mean[k] += m->colors[4 * v + k];
  }
  for (double& x : mean) x /= m->vertex_count();
  // shared/data/README.md: mean RGB about (164, 150, 151).
  EXPECT_NEAR(mean[0], 164, 1.5);
  EXPECT_NEAR(mean[1], 150, 1.5);
  EXPECT_NEAR(mean[2], 151, 1.5);
  EXPECT_NEAR(m->meta.bounds_min[0], 0.84, 0.01);
  EXPECT_NEAR(m->meta.bounds_max[1], 2.81, 0.01);
}

// A 2x1 m quad in an OBJ with an external PNG texture and an MTL.
void WriteObj(const std::string& dir, const std::string& extra_face = "", bool nan = false) {
  std::string obj =
      "mtllib room.mtl\n"
      "v 0 0 0\nv 2 0 0\nv 2 0 -1\nv 0 0 -1\n" +
      std::string(nan ? "v nan 0 0\n" : "v 5 0 0\n") +
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
      "usemtl floor\n"
      "f 1/1 2/2 3/3 4/4\n" +
      extra_face;
  ASSERT_OK(WriteFileAtomic(dir + "/room.obj", obj));
  ASSERT_OK(WriteFileAtomic(
      dir + "/room.mtl", std::string("newmtl floor\nKd 0.8 0.6 0.4\nmap_Kd textures/floor.png\n")));
}

TEST(SceneImportTest, ObjWithExternalTextureAndQuadTriangulated) {
  testing::TempDir dir;
  WriteObj(dir.path());
  ASSERT_OK(MakeDirs(dir / "textures"));
  std::vector<uint8_t> px(4 * 4 * 3, 200);
  auto png = EncodePng({4, 4, 3, 8}, px);
  ASSERT_OK(WriteFileAtomic(dir / "textures/floor.png", *png));
  auto m = Import(dir / "room.obj");
  ASSERT_OK_R(m);
  EXPECT_EQ(m->triangle_count(), 2u);
  ASSERT_EQ(m->textures.size(), 1u);
  EXPECT_EQ(m->textures[0].bytes, *png);  // original encoded bytes
  EXPECT_EQ(m->textures[0].mime, "image/png");
  ASSERT_EQ(m->materials.size(), m->materials.size());
  bool found = false;
  for (const auto& mat : m->materials) {
    if (mat.name == "floor") {
      found = true;
      EXPECT_EQ(mat.texture, 0);
      EXPECT_NEAR(mat.base_color[0], 0.8, 1e-6);
    }
  }
  EXPECT_TRUE(found);
  EXPECT_EQ(m->uvs.size(), 2 * m->vertex_count());
  ASSERT_EQ(m->meta.dependency_paths.size(), 1u);
  // Changing the texture changes the scene's source identity.
  auto before = SourceSha256({dir / "room.obj"}, m->meta.dependency_paths);
  px[0] = 1;
  ASSERT_OK(WriteFileAtomic(dir / "textures/floor.png", *EncodePng({4, 4, 3, 8}, px)));
  EXPECT_NE(*before, *SourceSha256({dir / "room.obj"}, m->meta.dependency_paths));
}

// habitat-sim samples an OBJ's textures as Magnum's Assimp importer hands
// them over: clamped to the edge unless the MTL says otherwise, trilinear;
// its untextured colour is Ka, a white Ka read as black.
TEST(SceneImportTest, ObjTexturesClampAndKaIsTheAmbientColour) {
  testing::TempDir dir;
  ASSERT_OK(MakeDirs(dir / "textures"));
  auto png = EncodePng({4, 4, 3, 8}, std::vector<uint8_t>(48, 200));
  ASSERT_OK(WriteFileAtomic(dir / "textures/floor.png", *png));
  ASSERT_OK(WriteFileAtomic(dir / "room.obj",
                            "mtllib room.mtl\nv 0 0 0\nv 2 0 0\nv 2 0 -1\nv 0 0 -1\n"
                            "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                            "usemtl floor\nf 1/1 2/2 3/3\nusemtl box\nf 1/1 3/3 4/4\n"
                            "usemtl white\nf 1/1 2/2 4/4\n"));
  ASSERT_OK(WriteFileAtomic(dir / "room.mtl",
                            "newmtl floor\nKd 0.8 0.6 0.4\nmap_Kd textures/floor.png\n"
                            "newmtl box\nKa 0.2 0.5 0.3\nKd 0.9 0.6 0.1\n"
                            "newmtl white\nKa 1 1 1\nKd 1 1 1\n"));
  auto m = Import(dir / "room.obj");
  ASSERT_OK_R(m);
  std::map<std::string, Material> by_name;
  for (const Material& mat : m->materials) by_name[mat.name] = mat;
  ASSERT_TRUE(by_name.count("floor") && by_name.count("box") && by_name.count("white"));
  const Sampler& s = by_name["floor"].sampler;
  EXPECT_EQ(s.wrap_u, TextureWrap::kClampToEdge);
  EXPECT_EQ(s.wrap_v, TextureWrap::kClampToEdge);
  EXPECT_TRUE(s.IsLinear());
  const std::array<float, 4> ka = {0.2f, 0.5f, 0.3f, 1};
  EXPECT_EQ(by_name["box"].ambient_color, ka);
  const std::array<float, 4> black = {0, 0, 0, 1};
  EXPECT_EQ(by_name["white"].ambient_color, black);
}

// A glTF file's samplers as habitat-sim reads them (Magnum's glTF importer):
// wrap modes and filters as given, trilinear repeat without a sampler, and
// no ambient colour (black).
TEST(SceneImportTest, GltfSamplersAreKeptAndItsAmbientIsBlack) {
  testing::TempDir dir;
  GlbScene g;
  g.png_images = {*EncodePng({2, 2, 3, 8}, std::vector<uint8_t>(12, 99))};
  GlbMaterial repeat{"repeat", {0.5f, 0.5f, 0.5f, 1}, 0};
  GlbMaterial clamp{"clamp", {1, 1, 1, 1}, 0};
  clamp.wrap_s = 33071;  // CLAMP_TO_EDGE
  clamp.wrap_t = 33648;  // MIRRORED_REPEAT
  GlbMaterial nearest{"nearest", {1, 1, 1, 1}, 0};
  nearest.mag_filter = 9728;  // NEAREST
  nearest.min_filter = 9729;  // LINEAR: no mipmaps
  GlbMaterial unset{"unset", {1, 1, 1, 1}, 0};
  unset.mag_filter = unset.min_filter = 0;  // left out: trilinear
  g.materials = {repeat, clamp, nearest, unset};
  for (int k = 0; k < 4; ++k) {
    GlbPrimitive q;
    q.positions = {0, 0, float(-k), 1, 0, float(-k), 1, 1, float(-k)};
    q.normals = {0, 0, 1, 0, 0, 1, 0, 0, 1};
    q.uvs = {0, 0, 1, 0, 1, 1};
    q.indices = {0, 1, 2};
    q.material = k;
    g.primitives.push_back(q);
  }
  auto bytes = WriteGlb(g);
  ASSERT_OK(WriteFileAtomic(dir / "s.glb", std::string(bytes.begin(), bytes.end())));
  auto m = Import(dir / "s.glb");
  ASSERT_OK_R(m);
  std::map<std::string, Material> by_name;
  for (const Material& mat : m->materials) by_name[mat.name] = mat;
  EXPECT_EQ(by_name["repeat"].sampler, Sampler{});
  EXPECT_EQ(by_name["clamp"].sampler.wrap_u, TextureWrap::kClampToEdge);
  EXPECT_EQ(by_name["clamp"].sampler.wrap_v, TextureWrap::kMirroredRepeat);
  EXPECT_EQ(by_name["nearest"].sampler.mag, TextureFilter::kNearest);
  EXPECT_EQ(by_name["nearest"].sampler.min, TextureFilter::kLinear);
  EXPECT_EQ(by_name["nearest"].sampler.mip, MipFilter::kNone);
  EXPECT_TRUE(by_name["unset"].sampler.IsLinear());
  const std::array<float, 4> black = {0, 0, 0, 1};
  for (const auto& [name, mat] : by_name) EXPECT_EQ(mat.ambient_color, black) << name;
}

TEST(SceneImportTest, MissingTextureIsAnErrorUnlessAllowed) {
  testing::TempDir dir;
  WriteObj(dir.path());
  auto m = Import(dir / "room.obj");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("room.obj"), std::string::npos) << m.status().message();
  EXPECT_NE(m.status().message().find("textures/floor.png"), std::string::npos);
  EXPECT_NE(m.status().message().find("--allow-missing-textures"), std::string::npos);
  SceneImportOptions o;
  o.allow_missing_textures = true;
  SceneImportReport report;
  auto ok = ImportScene({dir / "room.obj"}, o, &report);
  ASSERT_OK_R(ok);
  EXPECT_TRUE(ok->textures.empty());
  ASSERT_EQ(report.warnings.size(), 1u);
  EXPECT_NE(report.warnings[0].find("using the base colour"), std::string::npos);
}

TEST(SceneImportTest, DegenerateTrianglesAreDroppedAndCounted) {
  testing::TempDir dir;
  WriteObj(dir.path(), "f 1/1 2/2 5/1\nf 1/1 1/1 2/2\n");  // collinear, repeated index
  ASSERT_OK(MakeDirs(dir / "textures"));
  ASSERT_OK(WriteFileAtomic(dir / "textures/floor.png",
                            *EncodePng({1, 1, 3, 8}, std::vector<uint8_t>(3))));
  auto m = Import(dir / "room.obj");
  ASSERT_OK_R(m);
  EXPECT_EQ(m->triangle_count(), 2u);
  EXPECT_EQ(m->meta.degenerate_dropped, 2u);
}

TEST(SceneImportTest, NanVertexIsRejectedNamingTheFile) {
  testing::TempDir dir;
  WriteObj(dir.path(), "f 1/1 2/2 5/1\n", /*nan=*/true);
  SceneImportOptions o;
  o.allow_missing_textures = true;
  auto m = ImportScene({dir / "room.obj"}, o, nullptr);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("room.obj"), std::string::npos) << m.status().message();
  EXPECT_NE(m.status().message().find("NaN or infinite"), std::string::npos);
}

TEST(SceneImportTest, CorruptAndMissingFilesAreRejectedNamingTheFile) {
  testing::TempDir dir;
  std::string glb = *ReadFile(testing::SharedData("scenes/habitat_stage_floor1/stage_floor1.glb"));
  ASSERT_OK(WriteFileAtomic(dir / "cut.glb", glb.substr(0, glb.size() / 3)));
  auto m = Import(dir / "cut.glb");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("cut.glb"), std::string::npos) << m.status().message();
  ASSERT_OK(WriteFileAtomic(
      dir / "junk.ply", std::string("ply\nformat binary_little_endian 1.0\nelement vertex 99\n")));
  auto j = Import(dir / "junk.ply");
  ASSERT_FALSE(j.ok());
  EXPECT_NE(j.status().message().find("junk.ply"), std::string::npos);
  auto missing = Import(dir / "nope.glb");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("nope.glb: mesh file not found"), std::string::npos);
}

// Regression: Assimp 5.2.5 spins forever on a PLY cut inside its header or
// payload; the precheck must refuse it first.
TEST(SceneImportTest, TruncatedPlyIsRefusedInsteadOfHangingAssimp) {
  testing::TempDir dir;
  std::string ply =
      *ReadFile(testing::SharedData("scenes/redwood_apartment_frag_115/frag_115.ply"));
  ASSERT_OK(WriteFileAtomic(dir / "payload_cut.ply", ply.substr(0, ply.size() * 6 / 10)));
  auto a = Import(dir / "payload_cut.ply");
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("payload_cut.ply: PLY payload has"), std::string::npos)
      << a.status().message();
  ASSERT_OK(WriteFileAtomic(dir / "header_cut.ply", ply.substr(0, 120)));
  auto b = Import(dir / "header_cut.ply");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("no end_header"), std::string::npos) << b.status().message();
}

TEST(SceneImportTest, SeveralFilesMergeAndScaleApplies) {
  std::string a = testing::SharedData("scenes/habitat_stage_floor1/stage_floor1.glb");
  std::string b =
      testing::SharedData("scenes/habitat_simple_room/receptacle_mesh_simple_room_table.ply");
  SceneImportOptions o;
  o.scale = 2.0;  // the stage config of stage_floor1 says scale [2, 2, 2]
  auto m = ImportScene({a, b}, o, nullptr);
  ASSERT_OK_R(m);
  EXPECT_EQ(m->triangle_count(), 2048u + 2u);
  EXPECT_NEAR(m->meta.bounds_max[0], 20.0, 0.02);
  EXPECT_EQ(m->meta.source_paths.size(), 2u);
  EXPECT_EQ(m->material_ids.size(), m->triangle_count());
  for (uint32_t id : m->material_ids) EXPECT_LT(id, m->materials.size());
}

TEST(SceneImportTest, ColladaUpAxisIsAppliedByAssimp) {
  // A unit triangle in a Z_UP Collada file with its apex at z = 1: Assimp
  // rotates it to Y-up, so with the default --up y it stands on +Y.
  testing::TempDir dir;
  std::string dae = R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="g"><mesh>
    <source id="p"><float_array id="pa" count="9">0 0 0 1 0 0 0 0 1</float_array>
      <technique_common><accessor source="#pa" count="3" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n">
    <instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>)";
  ASSERT_OK(WriteFileAtomic(dir / "tri.dae", dae));
  auto m = Import(dir / "tri.dae");
  ASSERT_OK_R(m);
  EXPECT_EQ(m->triangle_count(), 1u);
  EXPECT_NEAR(m->meta.bounds_max[1], 1.0, 1e-5);
  EXPECT_NEAR(m->meta.bounds_min[1], 0.0, 1e-5);
}

TEST(SceneImportTest, OptionsAreValidated) {
  SceneImportOptions o;
  o.up = "w";
  EXPECT_FALSE(o.Validate().ok());
  o.up = "+w";
  EXPECT_FALSE(o.Validate().ok());
  o.up = "-z";
  EXPECT_TRUE(o.Validate().ok());
  o.up = "y";
  o.scale = 0;
  EXPECT_FALSE(o.Validate().ok());
  o.scale = 1;
  EXPECT_TRUE(o.Validate().ok());
  EXPECT_NE(OptionsKey(o), OptionsKey(SceneImportOptions{"z"}));
  EXPECT_EQ(OptionsKey(SceneImportOptions{"+z"}), OptionsKey(SceneImportOptions{"z"}));
}

}  // namespace
}  // namespace agnav::ingest
