#include "store/pack.h"

#include <cmath>
#include <cstring>
#include <filesystem>

#include "base/crc32.h"
#include "base/file.h"
#include "tests/test_util.h"

namespace agnav::store {
namespace {

ScenePack MakePack() {
  ScenePack p;
  SceneMesh& m = p.mesh;
  for (int i = 0; i < 300; ++i) {
    m.positions.insert(m.positions.end(), {i * 0.25f, std::sin(i * 0.1f), -i * 1e-3f});
    m.uvs.insert(m.uvs.end(), {i / 300.f, 1.5f - i / 100.f});
    m.colors.insert(m.colors.end(), {uint8_t(i), uint8_t(255 - i), 7, 255});
  }
  for (uint32_t t = 0; t + 2 < 300; ++t) {
    m.indices.insert(m.indices.end(), {t, t + 1, t + 2});
    m.material_ids.push_back(t % 2);
  }
  m.materials = {{"wood", {0.5f, 0.25f, 0.125f, 1}, 0}, {"paint", {1, 1, 1, 0.5f}, -1}};
  m.materials[0].sampler = {TextureWrap::kClampToEdge, TextureWrap::kMirroredRepeat,
                            TextureFilter::kNearest, TextureFilter::kLinear, MipFilter::kNearest};
  m.materials[1].ambient_color = {0.2f, 0.3f, 0.4f, 1};
  m.textures = {{"wood.png", "image/png", std::vector<uint8_t>(5000, 0x89)}};
  m.meta.source_paths = {"a.glb", "b.glb"};
  m.meta.dependency_paths = {"wood.png"};
  m.meta.source_sha256 = "abc";
  m.meta.up_axis = "z";
  m.meta.unit_scale = 0.01;
  m.meta.bounds_min = {0, -1, -0.3f};
  m.meta.bounds_max = {75, 1, 0};
  m.meta.degenerate_dropped = 3;
  m.meta.source_bytes = 12345;
  m.meta.options_key = "up=z";
  p.extra_sections[static_cast<uint32_t>(SectionType::kNavmesh)] = std::string(1000, 'n');
  p.extra_sections[999] = "future section";
  return p;
}

// Section table entry i: type at +0, offset at +8, stored size at +16.
struct Raw {
  uint32_t type;
  uint64_t offset, size;
};
std::vector<Raw> Table(const std::string& b) {
  uint32_t n;
  std::memcpy(&n, b.data() + 12, 4);
  std::vector<Raw> out;
  for (uint32_t i = 0; i < n; ++i) {
    Raw r;
    const char* p = b.data() + 32 + 40 * i;
    std::memcpy(&r.type, p, 4);
    std::memcpy(&r.offset, p + 8, 8);
    std::memcpy(&r.size, p + 16, 8);
    out.push_back(r);
  }
  return out;
}

TEST(PackTest, RoundTripIsBitExact) {
  testing::TempDir dir;
  ScenePack in = MakePack();
  auto stats = WritePack(dir / "s.agscene", in);
  ASSERT_OK_R(stats);
  EXPECT_EQ(stats->file_bytes, *FileSize(dir / "s.agscene"));
  auto out = ReadPack(dir / "s.agscene");
  ASSERT_OK_R(out);
  EXPECT_TRUE(out->mesh == in.mesh);
  EXPECT_EQ(out->extra_sections, in.extra_sections);
  // Writing what we read gives the same bytes.
  ASSERT_OK_R(WritePack(dir / "t.agscene", *out));
  EXPECT_EQ(*ReadFile(dir / "s.agscene"), *ReadFile(dir / "t.agscene"));
  EXPECT_EQ(ReadPackMeta(dir / "s.agscene")->up_axis, "z");
  auto mesh_only = ReadPack(dir / "s.agscene", {.extra_sections = false});
  ASSERT_OK_R(mesh_only);
  EXPECT_TRUE(mesh_only->mesh == in.mesh);
  EXPECT_TRUE(mesh_only->extra_sections.empty());
  // Only the two packs: no temp files are left behind.
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 2);
}

TEST(PackTest, FlippedByteIsRefusedNamingTheSection) {
  testing::TempDir dir;
  ASSERT_OK_R(WritePack(dir / "s.agscene", MakePack()));
  std::string good = *ReadFile(dir / "s.agscene");
  for (const Raw& r : Table(good)) {
    std::string bad = good;
    bad[r.offset + r.size / 2] ^= 0x01;
    auto res = ParsePack(bad, "s.agscene");
    ASSERT_FALSE(res.ok()) << SectionName(r.type);
    EXPECT_EQ(res.status().code(), Status::Code::kCorruption);
    EXPECT_EQ(res.status().message(),
              std::string("s.agscene: section '") + SectionName(r.type) + "': checksum mismatch");
  }
  std::string bad_table = good;
  bad_table[32 + 8] ^= 0x01;  // offset of the first section
  auto res = ParsePack(bad_table, "s.agscene");
  ASSERT_FALSE(res.ok());
  EXPECT_NE(res.status().message().find("section table checksum mismatch"), std::string::npos);
}

TEST(PackTest, TruncatedPackNamesTheCutSection) {
  testing::TempDir dir;
  ASSERT_OK_R(WritePack(dir / "s.agscene", MakePack()));
  std::string good = *ReadFile(dir / "s.agscene");
  auto table = Table(good);
  const Raw& textures = table[7];
  ASSERT_STREQ(SectionName(textures.type), "textures");
  ASSERT_OK(WriteFileAtomic(dir / "cut.agscene", good.substr(0, textures.offset + 10)));
  auto res = ReadPack(dir / "cut.agscene");
  ASSERT_FALSE(res.ok());
  EXPECT_NE(res.status().message().find("section 'textures' extends past the end of the file"),
            std::string::npos)
      << res.status().message();
  EXPECT_NE(res.status().message().find("cut.agscene"), std::string::npos);
  EXPECT_NE(ParsePack(good.substr(0, 20), "x").status().message().find("header truncated"),
            std::string::npos);
}

TEST(PackTest, UnknownVersionAndMagicAreRefused) {
  testing::TempDir dir;
  ASSERT_OK_R(WritePack(dir / "s.agscene", MakePack()));
  std::string b = *ReadFile(dir / "s.agscene");
  // Version 1 (before samplers and ambient colours) and a future version 3.
  for (uint32_t version : {1u, 3u}) {
    std::string other = b;
    std::memcpy(other.data() + 8, &version, 4);
    auto res = ParsePack(other, "s.agscene");
    ASSERT_FALSE(res.ok());
    EXPECT_EQ(res.status().code(), Status::Code::kUnsupported);
    EXPECT_NE(res.status().message().find("s.agscene: pack format version " +
                                          std::to_string(version) + " is not supported"),
              std::string::npos)
        << res.status().ToString();
    EXPECT_NE(res.status().message().find("re-ingest the scene"), std::string::npos);
  }
  std::string glb = b;
  std::memcpy(glb.data(), "glTF", 4);
  EXPECT_NE(ParsePack(glb, "x").status().message().find("not an .agscene pack"), std::string::npos);
}

// A materials section with a sampler value the format does not define (a
// hand-edited or hostile pack whose checksums were made to match) is
// refused, naming the section and the value.
TEST(PackTest, UnknownSamplerValueIsRefusedNamingIt) {
  ScenePack p = MakePack();
  testing::TempDir dir;
  ASSERT_OK_R(WritePack(dir / "s.agscene", p));
  auto good = ReadPack(dir / "s.agscene");
  ASSERT_OK_R(good);
  EXPECT_EQ(good->mesh.materials, p.mesh.materials);  // sampler and ambient round-trip
  std::string b = *ReadFile(dir / "s.agscene");
  const std::vector<Raw> table = Table(b);
  size_t entry = 0;
  while (entry < table.size() &&
         table[entry].type != static_cast<uint32_t>(SectionType::kMaterials))
    ++entry;
  ASSERT_LT(entry, table.size());
  char* e = b.data() + 32 + 40 * entry;
  uint32_t codec;
  std::memcpy(&codec, e + 4, 4);
  ASSERT_EQ(codec, 0u) << "the small materials section is stored raw";
  std::string section = b.substr(table[entry].offset, table[entry].size);
  const size_t at = section.find("\"clamp_to_edge\"");
  ASSERT_NE(at, std::string::npos);
  section.replace(at, 15, "\"clamp_to_fogs\"");  // same length
  b.replace(table[entry].offset, table[entry].size, section);
  const uint32_t crc = Crc32(section.data(), section.size());
  std::memcpy(e + 32, &crc, 4);
  uint32_t table_crc = Crc32(b.data(), 24);
  table_crc = Crc32(b.data() + 32, 40 * table.size(), table_crc);
  std::memcpy(b.data() + 24, &table_crc, 4);
  auto res = ParsePack(b, "s.agscene");
  ASSERT_FALSE(res.ok());
  EXPECT_EQ(res.status().code(), Status::Code::kCorruption);
  EXPECT_NE(res.status().message().find("materials"), std::string::npos) << res.status().ToString();
  EXPECT_NE(res.status().message().find("sampler.wrap_u: unknown value 'clamp_to_fogs'"),
            std::string::npos)
      << res.status().ToString();
}

TEST(PackTest, ChecksummedButInconsistentContentIsRefused) {
  // A pack whose CRCs match but whose indices point past the vertices (a
  // writer bug) must not reach the renderer.
  ScenePack p = MakePack();
  p.mesh.indices[5] = 100000;
  testing::TempDir dir;
  ASSERT_OK_R(WritePack(dir / "s.agscene", p));
  auto res = ReadPack(dir / "s.agscene");
  ASSERT_FALSE(res.ok());
  EXPECT_NE(res.status().message().find("section 'indices': index out of range"),
            std::string::npos);
}

}  // namespace
}  // namespace agnav::store
