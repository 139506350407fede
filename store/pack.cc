#include "store/pack.h"

#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>

#include "base/crc32.h"
#include "base/file.h"
#include "store/zstd_codec.h"

namespace agnav::store {
namespace {

using Json = nlohmann::json;

constexpr size_t kHeaderBytes = 32;
constexpr size_t kEntryBytes = 40;
constexpr uint32_t kCodecRaw = 0;
constexpr uint32_t kCodecZstd = 1;

struct Entry {
  uint32_t type = 0;
  uint32_t codec = kCodecZstd;
  uint64_t offset = 0;
  uint64_t stored_size = 0;
  uint64_t raw_size = 0;
  uint32_t crc = 0;
  uint32_t filter = 0;  // kFilter*: reversible transform applied before compression
};

// Filters make geometry compress better and decode faster. Frozen ids.
constexpr uint32_t kFilterNone = 0;
constexpr uint32_t kFilterDelta32 = 1;   // uint32 stream: zigzag(x[i] - x[i-1])
constexpr uint32_t kFilterShuffle4 = 2;  // 4-byte words split into 4 byte planes

void ApplyFilter(uint32_t filter, std::string* bytes) {
  size_t n = bytes->size() / 4;
  if (filter == kFilterDelta32) {
    uint32_t prev = 0;
    for (size_t i = 0; i < n; ++i) {
      uint32_t v;
      std::memcpy(&v, bytes->data() + 4 * i, 4);
      int32_t d = static_cast<int32_t>(v - prev);
      uint32_t z = (static_cast<uint32_t>(d) << 1) ^ static_cast<uint32_t>(d >> 31);
      std::memcpy(bytes->data() + 4 * i, &z, 4);
      prev = v;
    }
  } else if (filter == kFilterShuffle4) {
    std::string out(bytes->size(), '\0');
    for (size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 4; ++k) out[k * n + i] = (*bytes)[4 * i + k];
    }
    *bytes = std::move(out);
  }
}

// Undoes ApplyFilter in place. REQUIRES: size a multiple of 4 for filters != none.
void RemoveFilter(uint32_t filter, std::span<uint8_t> bytes, std::string* scratch) {
  size_t n = bytes.size() / 4;
  if (filter == kFilterDelta32) {
    uint32_t prev = 0;
    for (size_t i = 0; i < n; ++i) {
      uint32_t z;
      std::memcpy(&z, bytes.data() + 4 * i, 4);
      uint32_t d = (z >> 1) ^ (0u - (z & 1));
      prev += d;
      std::memcpy(bytes.data() + 4 * i, &prev, 4);
    }
  } else if (filter == kFilterShuffle4) {
    scratch->assign(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    for (size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 4; ++k) bytes[4 * i + k] = static_cast<uint8_t>((*scratch)[k * n + i]);
    }
  }
}

uint32_t FilterFor(uint32_t type) {
  switch (static_cast<SectionType>(type)) {
    case SectionType::kIndices:
    case SectionType::kMaterialIds:
      return kFilterDelta32;
    case SectionType::kPositions:
    case SectionType::kUvs:
      return kFilterShuffle4;
    default:
      return kFilterNone;
  }
}

template <typename T>
void Put(std::string* out, T v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
T Get(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

template <typename T>
std::string Bytes(const std::vector<T>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

Json MetaToJson(const SceneMeta& m) {
  return Json{{"source_paths", m.source_paths},   {"dependency_paths", m.dependency_paths},
              {"source_sha256", m.source_sha256}, {"up_axis", m.up_axis},
              {"unit_scale", m.unit_scale},       {"bounds_min", m.bounds_min},
              {"bounds_max", m.bounds_max},       {"degenerate_dropped", m.degenerate_dropped},
              {"source_bytes", m.source_bytes},   {"options_key", m.options_key}};
}

Result<SceneMeta> MetaFromJson(const std::string& text, const std::string& where) {
  SceneMeta m;
  try {
    Json j = Json::parse(text);
    m.source_paths = j.at("source_paths").get<std::vector<std::string>>();
    m.dependency_paths = j.at("dependency_paths").get<std::vector<std::string>>();
    m.source_sha256 = j.at("source_sha256").get<std::string>();
    m.up_axis = j.at("up_axis").get<std::string>();
    m.unit_scale = j.at("unit_scale").get<double>();
    m.bounds_min = j.at("bounds_min").get<std::array<float, 3>>();
    m.bounds_max = j.at("bounds_max").get<std::array<float, 3>>();
    m.degenerate_dropped = j.at("degenerate_dropped").get<uint64_t>();
    m.source_bytes = j.at("source_bytes").get<uint64_t>();
    m.options_key = j.at("options_key").get<std::string>();
  } catch (const Json::exception& e) {
    return Status::Corruption(where + ": section 'meta': " + e.what());
  }
  return m;
}

// The sampler's enums as the pack spells them (docs/formats.md; frozen).
constexpr const char* kWrapNames[] = {"repeat", "clamp_to_edge", "mirrored_repeat"};
constexpr const char* kFilterNames[] = {"nearest", "linear"};
constexpr const char* kMipNames[] = {"none", "nearest", "linear"};

template <typename E, size_t N>
E EnumNamed(const Json& j, const char* key, const char* const (&names)[N]) {
  const std::string v = j.at(key).get<std::string>();
  for (size_t i = 0; i < N; ++i) {
    if (v == names[i]) return static_cast<E>(i);
  }
  throw std::invalid_argument(std::string("sampler.") + key + ": unknown value '" + v + "'");
}

Json SamplerToJson(const Sampler& s) {
  return {{"wrap_u", kWrapNames[static_cast<int>(s.wrap_u)]},
          {"wrap_v", kWrapNames[static_cast<int>(s.wrap_v)]},
          {"mag", kFilterNames[static_cast<int>(s.mag)]},
          {"min", kFilterNames[static_cast<int>(s.min)]},
          {"mip", kMipNames[static_cast<int>(s.mip)]}};
}

Sampler SamplerFromJson(const Json& j) {
  Sampler s;
  s.wrap_u = EnumNamed<TextureWrap>(j, "wrap_u", kWrapNames);
  s.wrap_v = EnumNamed<TextureWrap>(j, "wrap_v", kWrapNames);
  s.mag = EnumNamed<TextureFilter>(j, "mag", kFilterNames);
  s.min = EnumNamed<TextureFilter>(j, "min", kFilterNames);
  s.mip = EnumNamed<MipFilter>(j, "mip", kMipNames);
  return s;
}

std::string MaterialsToJson(const std::vector<Material>& mats) {
  Json arr = Json::array();
  for (const Material& m : mats) {
    arr.push_back({{"name", m.name},
                   {"base_color", m.base_color},
                   {"texture", m.texture},
                   {"ambient_color", m.ambient_color},
                   {"sampler", SamplerToJson(m.sampler)}});
  }
  return arr.dump();
}

// REQUIRES: `raw` is the materials section; throws Json::exception or
// std::invalid_argument on a bad shape.
std::vector<Material> MaterialsFromJson(const std::string& raw) {
  std::vector<Material> out;
  for (const auto& j : Json::parse(raw)) {
    Material mat;
    mat.name = j.at("name").get<std::string>();
    mat.base_color = j.at("base_color").get<std::array<float, 4>>();
    mat.texture = j.at("texture").get<int32_t>();
    mat.ambient_color = j.at("ambient_color").get<std::array<float, 4>>();
    mat.sampler = SamplerFromJson(j.at("sampler"));
    out.push_back(std::move(mat));
  }
  return out;
}

std::string TexturesToBytes(const std::vector<Texture>& texs) {
  std::string out;
  Put<uint32_t>(&out, static_cast<uint32_t>(texs.size()));
  for (const Texture& t : texs) {
    Put<uint32_t>(&out, static_cast<uint32_t>(t.name.size()));
    out += t.name;
    Put<uint32_t>(&out, static_cast<uint32_t>(t.mime.size()));
    out += t.mime;
    Put<uint64_t>(&out, t.bytes.size());
    out.append(reinterpret_cast<const char*>(t.bytes.data()), t.bytes.size());
  }
  return out;
}

Status ParseTextures(const std::string& raw, std::vector<Texture>* out) {
  size_t pos = 0;
  auto need = [&](size_t n) { return pos + n <= raw.size(); };
  if (!need(4)) return Status::Corruption("record table truncated");
  uint32_t count = Get<uint32_t>(raw.data());
  pos = 4;
  for (uint32_t i = 0; i < count; ++i) {
    Texture t;
    for (std::string* s : {&t.name, &t.mime}) {
      if (!need(4)) return Status::Corruption("texture " + std::to_string(i) + " truncated");
      uint32_t len = Get<uint32_t>(raw.data() + pos);
      pos += 4;
      if (!need(len)) return Status::Corruption("texture " + std::to_string(i) + " truncated");
      s->assign(raw, pos, len);
      pos += len;
    }
    if (!need(8)) return Status::Corruption("texture " + std::to_string(i) + " truncated");
    uint64_t len = Get<uint64_t>(raw.data() + pos);
    pos += 8;
    if (!need(len)) return Status::Corruption("texture " + std::to_string(i) + " truncated");
    t.bytes.assign(raw.begin() + pos, raw.begin() + pos + len);
    pos += len;
    out->push_back(std::move(t));
  }
  if (pos != raw.size()) return Status::Corruption("trailing bytes after the last texture");
  return Status::Ok();
}

}  // namespace

const char* SectionName(uint32_t type) {
  switch (static_cast<SectionType>(type)) {
    case SectionType::kMeta:
      return "meta";
    case SectionType::kPositions:
      return "positions";
    case SectionType::kIndices:
      return "indices";
    case SectionType::kUvs:
      return "uvs";
    case SectionType::kColors:
      return "colors";
    case SectionType::kMaterialIds:
      return "material_ids";
    case SectionType::kMaterials:
      return "materials";
    case SectionType::kTextures:
      return "textures";
    case SectionType::kNavmesh:
      return "navmesh";
    case SectionType::kNavmeshInfo:
      return "navmesh_info";
  }
  return "unknown";
}

Result<PackStats> WritePack(const std::string& path, const ScenePack& pack,
                            const PackWriteOptions& options) {
  const SceneMesh& m = pack.mesh;
  CHECK(m.positions.size() % 3 == 0 && m.indices.size() % 3 == 0);
  CHECK(m.material_ids.size() == m.triangle_count());
  std::vector<std::pair<uint32_t, std::string>> raw;
  auto add = [&](SectionType t, std::string bytes) {
    raw.emplace_back(static_cast<uint32_t>(t), std::move(bytes));
  };
  add(SectionType::kMeta, MetaToJson(m.meta).dump());
  add(SectionType::kPositions, Bytes(m.positions));
  add(SectionType::kIndices, Bytes(m.indices));
  if (!m.uvs.empty()) add(SectionType::kUvs, Bytes(m.uvs));
  if (!m.colors.empty()) add(SectionType::kColors, Bytes(m.colors));
  add(SectionType::kMaterialIds, Bytes(m.material_ids));
  add(SectionType::kMaterials, MaterialsToJson(m.materials));
  add(SectionType::kTextures, TexturesToBytes(m.textures));
  for (const auto& [type, bytes] : pack.extra_sections) raw.emplace_back(type, bytes);

  std::vector<Entry> entries;
  std::vector<std::string> stored;
  PackStats stats;
  uint64_t offset = kHeaderBytes + kEntryBytes * raw.size();
  for (auto& [type, bytes] : raw) {
    Entry e;
    e.type = type;
    e.raw_size = bytes.size();
    e.filter = bytes.size() % 4 == 0 ? FilterFor(type) : kFilterNone;
    ApplyFilter(e.filter, &bytes);
    // Already-compressed payloads (textures) gain nothing from zstd: store raw.
    std::string z = ZstdCompress(
        std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()),
        options.zstd_level);
    // Raw when zstd saves little: raw sections load faster, and small ones pay
    // zstd's fixed per-frame cost (entropy tables) for almost no gain.
    bool worth_it = z.size() < bytes.size() * 15 / 16 &&
                    (bytes.size() >= (256u << 10) || z.size() < bytes.size() / 2);
    if (worth_it) {
      e.codec = kCodecZstd;
      stored.push_back(std::move(z));
    } else {
      e.codec = kCodecRaw;
      stored.push_back(std::move(bytes));
    }
    e.stored_size = stored.back().size();
    e.offset = offset;
    e.crc = Crc32(stored.back().data(), stored.back().size());
    offset += e.stored_size;
    stats.section_bytes[SectionName(type)] += e.stored_size;
    entries.push_back(e);
  }

  std::string out;
  out.reserve(offset);
  out.append(kPackMagic, sizeof(kPackMagic));
  Put<uint32_t>(&out, kPackVersion);
  Put<uint32_t>(&out, static_cast<uint32_t>(entries.size()));
  Put<uint64_t>(&out, offset);
  size_t crc_pos = out.size();
  Put<uint32_t>(&out, 0);
  Put<uint32_t>(&out, 0);
  for (const Entry& e : entries) {
    Put(&out, e.type);
    Put(&out, e.codec);
    Put(&out, e.offset);
    Put(&out, e.stored_size);
    Put(&out, e.raw_size);
    Put(&out, e.crc);
    Put(&out, e.filter);
  }
  uint32_t table_crc = Crc32(out.data(), crc_pos);
  table_crc = Crc32(out.data() + kHeaderBytes, out.size() - kHeaderBytes, table_crc);
  std::memcpy(out.data() + crc_pos, &table_crc, 4);
  for (const std::string& s : stored) out += s;
  CHECK(out.size() == offset);
  RETURN_IF_ERROR(WriteFileAtomic(path, out));
  stats.file_bytes = out.size();
  return stats;
}

namespace {

// Parses and verifies header and table; fills `entries`.
Status ParseTable(const std::string& b, const std::string& origin, std::vector<Entry>* entries) {
  if (b.size() < kHeaderBytes) {
    return Status::Corruption(origin + ": header truncated (" + std::to_string(b.size()) +
                              " bytes; not an .agscene pack?)");
  }
  if (std::memcmp(b.data(), kPackMagic, sizeof(kPackMagic)) != 0) {
    return Status::Corruption(origin + ": bad magic: not an .agscene pack");
  }
  uint32_t version = Get<uint32_t>(b.data() + 8);
  if (version != kPackVersion) {
    return Status::Unsupported(origin + ": pack format version " + std::to_string(version) +
                               " is not supported (this agnav reads version " +
                               std::to_string(kPackVersion) + "); re-ingest the scene");
  }
  uint32_t count = Get<uint32_t>(b.data() + 12);
  uint64_t file_size = Get<uint64_t>(b.data() + 16);
  if (count > 4096 || b.size() < kHeaderBytes + size_t(count) * kEntryBytes) {
    return Status::Corruption(origin + ": section table truncated or corrupt");
  }
  uint32_t crc = Crc32(b.data(), 24);
  crc = Crc32(b.data() + kHeaderBytes, size_t(count) * kEntryBytes, crc);
  if (crc != Get<uint32_t>(b.data() + 24)) {
    return Status::Corruption(origin + ": section table checksum mismatch (header corrupt)");
  }
  for (uint32_t i = 0; i < count; ++i) {
    const char* p = b.data() + kHeaderBytes + size_t(i) * kEntryBytes;
    Entry e;
    e.type = Get<uint32_t>(p);
    e.codec = Get<uint32_t>(p + 4);
    e.offset = Get<uint64_t>(p + 8);
    e.stored_size = Get<uint64_t>(p + 16);
    e.raw_size = Get<uint64_t>(p + 24);
    e.crc = Get<uint32_t>(p + 32);
    e.filter = Get<uint32_t>(p + 36);
    if (e.filter > kFilterShuffle4) {
      return Status::Unsupported(origin + ": section '" + SectionName(e.type) +
                                 "': unknown filter " + std::to_string(e.filter));
    }
    if (e.filter != kFilterNone && e.raw_size % 4 != 0) {
      return Status::Corruption(origin + ": section '" + SectionName(e.type) + "': filter " +
                                std::to_string(e.filter) + " needs a multiple of 4 bytes, not " +
                                std::to_string(e.raw_size));
    }
    if (e.offset + e.stored_size > b.size()) {
      return Status::Corruption(origin + ": section '" + SectionName(e.type) +
                                "' extends past the end of the file (" + std::to_string(b.size()) +
                                " of " + std::to_string(file_size) + " bytes): truncated pack");
    }
    entries->push_back(e);
  }
  if (b.size() != file_size) {
    return Status::Corruption(origin + ": file is " + std::to_string(b.size()) +
                              " bytes, header says " + std::to_string(file_size));
  }
  return Status::Ok();
}

// Verifies a section's checksum and decompresses it into `out` (exactly its raw size).
Status SectionInto(const std::string& b, const Entry& e, const std::string& origin,
                   std::span<uint8_t> out) {
  std::string where = origin + ": section '" + SectionName(e.type) + "'";
  const char* p = b.data() + e.offset;
  if (Crc32(p, e.stored_size) != e.crc) return Status::Corruption(where + ": checksum mismatch");
  if (out.size() != e.raw_size) return Status::Corruption(where + ": size mismatch");
  if (e.codec == kCodecRaw) {
    if (e.stored_size != e.raw_size) return Status::Corruption(where + ": size mismatch");
    std::memcpy(out.data(), p, e.stored_size);
  } else if (e.codec == kCodecZstd) {
    Status s = ZstdDecompress(
        std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(p), e.stored_size), out);
    if (!s.ok()) return s.WithContext(where);
  } else {
    return Status::Unsupported(where + ": unknown codec " + std::to_string(e.codec));
  }
  thread_local std::string scratch;
  RemoveFilter(e.filter, out, &scratch);
  return Status::Ok();
}

constexpr uint64_t kMaxSectionBytes = uint64_t(1) << 36;

Result<std::string> SectionBytes(const std::string& b, const Entry& e, const std::string& origin) {
  if (e.raw_size > kMaxSectionBytes) {
    return Status::Corruption(origin + ": section '" + SectionName(e.type) + "': implausible size");
  }
  std::string out(e.raw_size, '\0');
  RETURN_IF_ERROR(SectionInto(
      b, e, origin, std::span<uint8_t>(reinterpret_cast<uint8_t*>(out.data()), out.size())));
  return out;
}

// Decompresses an array section straight into a typed vector (no extra copy).
template <typename T>
Status SectionArray(const std::string& b, const Entry& e, const std::string& origin, size_t group,
                    std::vector<T>* out) {
  if (e.raw_size % (sizeof(T) * group) != 0 || e.raw_size > kMaxSectionBytes) {
    return Status::Corruption(origin + ": section '" + SectionName(e.type) + "': size " +
                              std::to_string(e.raw_size) + " is not a multiple of " +
                              std::to_string(sizeof(T) * group));
  }
  out->resize(e.raw_size / sizeof(T));
  return SectionInto(b, e, origin,
                     std::span<uint8_t>(reinterpret_cast<uint8_t*>(out->data()), e.raw_size));
}

}  // namespace

Result<ScenePack> ParsePack(const std::string& b, const std::string& origin,
                            const PackReadOptions& options) {
  std::vector<Entry> entries;
  RETURN_IF_ERROR(ParseTable(b, origin, &entries));
  ScenePack pack;
  SceneMesh& m = pack.mesh;
  bool seen_meta = false, seen_pos = false, seen_idx = false, seen_mat = false, seen_mid = false;
  for (const Entry& e : entries) {
    std::string where = origin + ": section '" + SectionName(e.type) + "'";
    Status s;
    switch (static_cast<SectionType>(e.type)) {
      case SectionType::kPositions:
        s = SectionArray(b, e, origin, 3, &m.positions);
        seen_pos = true;
        break;
      case SectionType::kIndices:
        s = SectionArray(b, e, origin, 3, &m.indices);
        seen_idx = true;
        break;
      case SectionType::kUvs:
        s = SectionArray(b, e, origin, 2, &m.uvs);
        break;
      case SectionType::kColors:
        s = SectionArray(b, e, origin, 4, &m.colors);
        break;
      case SectionType::kMaterialIds:
        s = SectionArray(b, e, origin, 1, &m.material_ids);
        seen_mid = true;
        break;
      default: {
        bool known = e.type == static_cast<uint32_t>(SectionType::kMeta) ||
                     e.type == static_cast<uint32_t>(SectionType::kMaterials) ||
                     e.type == static_cast<uint32_t>(SectionType::kTextures);
        if (!known && !options.extra_sections) break;
        ASSIGN_OR_RETURN(std::string raw, SectionBytes(b, e, origin));
        if (e.type == static_cast<uint32_t>(SectionType::kMeta)) {
          ASSIGN_OR_RETURN(m.meta, MetaFromJson(raw, origin));
          seen_meta = true;
        } else if (e.type == static_cast<uint32_t>(SectionType::kMaterials)) {
          try {
            m.materials = MaterialsFromJson(raw);
          } catch (const std::exception& ex) {  // Json::exception, std::invalid_argument
            s = Status::Corruption(where + ": " + ex.what());
          }
          seen_mat = true;
        } else if (e.type == static_cast<uint32_t>(SectionType::kTextures)) {
          s = ParseTextures(raw, &m.textures).WithContext(where);
        } else {
          pack.extra_sections[e.type] = std::move(raw);
        }
      }
    }
    if (!s.ok()) return s;
  }
  if (!seen_meta || !seen_pos || !seen_idx || !seen_mat || !seen_mid) {
    return Status::Corruption(origin + ": a required section is missing");
  }
  // Cross-section consistency, so later stages can index without checks.
  size_t nv = m.vertex_count(), nt = m.triangle_count();
  if (!m.uvs.empty() && m.uvs.size() != 2 * nv) {
    return Status::Corruption(origin + ": section 'uvs': vertex count mismatch");
  }
  if (!m.colors.empty() && m.colors.size() != 4 * nv) {
    return Status::Corruption(origin + ": section 'colors': vertex count mismatch");
  }
  if (m.material_ids.size() != nt) {
    return Status::Corruption(origin + ": section 'material_ids': triangle count mismatch");
  }
  for (uint32_t i : m.indices) {
    if (i >= nv) return Status::Corruption(origin + ": section 'indices': index out of range");
  }
  for (uint32_t id : m.material_ids) {
    if (id >= m.materials.size()) {
      return Status::Corruption(origin + ": section 'material_ids': material id out of range");
    }
  }
  for (const Material& mat : m.materials) {
    if (mat.texture >= static_cast<int32_t>(m.textures.size()) || mat.texture < -1) {
      return Status::Corruption(origin + ": section 'materials': texture index out of range");
    }
  }
  return pack;
}

Result<ScenePack> ReadPack(const std::string& path, const PackReadOptions& options) {
  ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  return ParsePack(bytes, path, options);
}

Result<SceneMeta> ReadPackMeta(const std::string& path, std::vector<uint32_t>* section_types) {
  ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  std::vector<Entry> entries;
  RETURN_IF_ERROR(ParseTable(bytes, path, &entries));
  std::optional<SceneMeta> meta;
  for (const Entry& e : entries) {
    if (section_types) section_types->push_back(e.type);
    if (e.type == static_cast<uint32_t>(SectionType::kMeta)) {
      ASSIGN_OR_RETURN(std::string raw, SectionBytes(bytes, e, path));
      ASSIGN_OR_RETURN(meta, MetaFromJson(raw, path));
    } else if (Crc32(bytes.data() + e.offset, e.stored_size) != e.crc) {
      return Status::Corruption(path + ": section '" + SectionName(e.type) +
                                "': checksum mismatch");
    }
  }
  if (!meta) return Status::Corruption(path + ": section 'meta' is missing");
  return *meta;
}

Result<std::optional<std::string>> ReadPackSection(const std::string& path, uint32_t type) {
  ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  std::vector<Entry> entries;
  RETURN_IF_ERROR(ParseTable(bytes, path, &entries));
  for (const Entry& e : entries) {
    if (e.type != type) continue;
    ASSIGN_OR_RETURN(std::string raw, SectionBytes(bytes, e, path));
    return std::optional<std::string>(std::move(raw));
  }
  return std::optional<std::string>();
}

}  // namespace agnav::store
