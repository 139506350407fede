#include "ingest/synth_apartment.h"

#include <set>

#include "base/file.h"
#include "base/png.h"
#include "ingest/scene_import.h"
#include "ingest/synth_textures.h"
#include "tests/test_util.h"

namespace agnav::ingest {
namespace {

TEST(SynthTest, SameSeedSameBytesOtherSeedOtherBytes) {
  testing::TempDir a, b, c;
  SynthOptions o;
  o.scenes = 2;
  o.seed = 42;
  o.out_dir = a.path();
  ASSERT_OK_R(WriteSynthDataset(o));
  o.out_dir = b.path();
  ASSERT_OK_R(WriteSynthDataset(o));
  o.out_dir = c.path();
  o.seed = 43;
  ASSERT_OK_R(WriteSynthDataset(o));
  for (const char* f :
       {"scenes/synth_000.glb", "scenes/synth_001.glb", "scenes/synth_000.layout.json"}) {
    EXPECT_EQ(*ReadFile(a / f), *ReadFile(b / f)) << f;
    EXPECT_NE(*ReadFile(a / f), *ReadFile(c / f)) << f;
  }
  EXPECT_NE(*ReadFile(a / "scenes/synth_000.glb"), *ReadFile(a / "scenes/synth_001.glb"));
}

TEST(SynthTest, ApartmentsHaveRoomsDoorsFurnitureAndReadableSigns) {
  std::set<std::string> types, objects;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    auto apt = GenerateApartment(seed, ApartmentOptions{});
    ASSERT_OK_R(apt);
    EXPECT_EQ(apt->rooms.size(), 6u);
    EXPECT_GE(apt->doors.size(), apt->rooms.size() - 1);  // connected through the hallway
    for (const auto& r : apt->rooms) types.insert(r.type);
    for (const auto& o : apt->objects) objects.insert(o.type);
    // Every door has a sign on at least one side, naming the room behind it
    // with an arrow towards the door.
    std::set<int> signed_doors;
    for (const auto& s : apt->signs) {
      signed_doors.insert(s.door);
      const SynthDoor& d = apt->doors[s.door];
      int other = d.room_a == s.room ? d.room_b : d.room_a;
      const std::string& name = apt->rooms[other].name;
      EXPECT_TRUE(s.text == name + " >" || s.text == "< " + name) << s.text;
      EXPECT_NEAR(s.center[1], 1.55, 1e-9);
    }
    EXPECT_EQ(signed_doors.size(), apt->doors.size());
  }
  for (const char* t : {"bedroom", "kitchen", "bathroom", "living_room", "hallway", "office"}) {
    EXPECT_TRUE(types.count(t)) << t;
  }
  for (const char* o : {"bed", "sofa", "fridge", "toilet", "desk", "bathtub"}) {
    EXPECT_TRUE(objects.count(o)) << o;
  }
}

TEST(SynthTest, SignTextureSpellsTheWord) {
  // 128x64 plate: glyph scale 4, so "I" is 20 px wide starting at x = 54 and
  // its stem (font column 2) covers x = 62..65 over rows 18..45.
  synth::Image img = synth::SignTexture("I", {0, 0, 0}, {255, 255, 255}, 128, 64);
  auto ink = [&](int x, int y) { return img.rgb[3 * (y * 128 + x)] == 0; };
  int stem = 0;
  for (int y = 18; y <= 45; ++y) stem += ink(63, y);
  EXPECT_EQ(stem, 28);
  EXPECT_FALSE(ink(58, 30));  // beside the stem: plate
  EXPECT_TRUE(ink(58, 18));   // the serif of the top bar
  EXPECT_FALSE(ink(63, 14));  // above the letter
  EXPECT_TRUE(ink(5, 30));    // the border
}

TEST(SynthTest, TargetTrianglesAndIngestThroughAssimp) {
  testing::TempDir dir;
  SynthOptions o;
  o.out_dir = dir.path();
  o.scenes = 1;
  o.apartment.target_tris = 200000;
  auto files = WriteSynthDataset(o);
  ASSERT_OK_R(files);
  const SynthSceneFile& f = files->scenes[0];
  EXPECT_GE(f.triangles, 200000);
  EXPECT_LT(f.triangles, 230000);
  auto mesh = ImportScene({f.glb_path}, SceneImportOptions{}, nullptr);
  ASSERT_OK_R(mesh);
  EXPECT_EQ(static_cast<int64_t>(mesh->triangle_count()), f.triangles);
  EXPECT_EQ(mesh->meta.degenerate_dropped, 0u);
  // Embedded PNG textures survive as PNG bytes; signs are among them.
  ASSERT_GT(mesh->textures.size(), 10u);
  for (const Texture& t : mesh->textures) {
    EXPECT_EQ(t.mime, "image/png");
    ASSERT_OK_R(PeekPng(t.bytes));
  }
  int sign_materials = 0;
  for (const Material& m : mesh->materials)
    sign_materials += m.name.rfind("sign_", 0) == 0 && m.texture >= 0;
  EXPECT_GT(sign_materials, 0);
  // Floor at y = 0, ceiling at the wall height.
  EXPECT_NEAR(mesh->meta.bounds_min[1], 0.0, 1e-6);
  EXPECT_NEAR(mesh->meta.bounds_max[1], 2.7, 1e-6);
  Json layout = Json::parse(*ReadFile(f.layout_path));
  EXPECT_EQ(layout["rooms"].size(), 6u);
  EXPECT_EQ(layout["signs"].size(), static_cast<size_t>(f.signs));
}

TEST(SynthTest, OptionsAreChecked) {
  ApartmentOptions o;
  o.rooms = 1;
  EXPECT_FALSE(GenerateApartment(1, o).ok());
  o.rooms = 3;  // rooms in a row, no hallway
  auto apt = GenerateApartment(1, o);
  ASSERT_OK_R(apt);
  EXPECT_EQ(apt->rooms.size(), 3u);
  EXPECT_EQ(apt->doors.size(), 2u);
}

}  // namespace
}  // namespace agnav::ingest
