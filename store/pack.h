// The .agscene pack: one file per scene holding its SceneMesh and any extra
// sections later stages add (the navmesh). Format spec: docs/formats.md.
//
// Writing goes to a temp file that is renamed into place. Reading verifies
// the header checksum, the format version and every section's CRC-32 before
// decompressing; errors name the file and the section.
//
// Thread safety: free functions; a ScenePack is a value.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "base/status.h"
#include "store/scene_mesh.h"

namespace agnav::store {

// Frozen section type ids (never renumber; add new ones at the end).
enum class SectionType : uint32_t {
  kMeta = 1,          // JSON object (SceneMeta)
  kPositions = 2,     // float32[3 * vertices]
  kIndices = 3,       // uint32[3 * triangles]
  kUvs = 4,           // float32[2 * vertices], optional
  kColors = 5,        // uint8[4 * vertices], optional
  kMaterialIds = 6,   // uint32[triangles]
  kMaterials = 7,     // JSON array
  kTextures = 8,      // binary records, see docs/formats.md
  kNavmesh = 16,      // Recast NavMeshSet, Habitat's .navmesh format (nav/), optional
  kNavmeshInfo = 17,  // JSON: how the navmesh was made (settings or imported file), optional
};

const char* SectionName(uint32_t type);

inline constexpr char kPackMagic[8] = {'A', 'G', 'S', 'C', 'E', 'N', 'E', '\x1a'};
// 2: materials carry their sampler (wrap modes, filters) and ambient colour.
inline constexpr uint32_t kPackVersion = 2;

struct ScenePack {
  SceneMesh mesh;
  // Sections this module does not interpret (e.g. kNavmesh), raw bytes by type id.
  std::map<uint32_t, std::string> extra_sections;
};

struct PackWriteOptions {
  int zstd_level = 3;  // [1, 19]; 3 balances ingest time and pack size
};

struct PackStats {
  uint64_t file_bytes = 0;
  std::map<std::string, uint64_t> section_bytes;  // stored (compressed) bytes by section name
};

Result<PackStats> WritePack(const std::string& path, const ScenePack& pack,
                            const PackWriteOptions& options = {});
struct PackReadOptions {
  bool extra_sections =
      true;  // false: only the SceneMesh (no navmesh etc.; they are not even read)
};
Result<ScenePack> ReadPack(const std::string& path, const PackReadOptions& options = {});
// Parses pack bytes already in memory; `origin` names them in errors.
Result<ScenePack> ParsePack(const std::string& bytes, const std::string& origin,
                            const PackReadOptions& options = {});
// Reads the metadata section and verifies every section's checksum, without
// decompressing geometry: cheap proof that a pack is intact.
// `section_types` (optional) receives the type ids of all sections present.
Result<SceneMeta> ReadPackMeta(const std::string& path,
                               std::vector<uint32_t>* section_types = nullptr);
// One section's bytes (checksum verified, decompressed), without
// decompressing the others (a navmesh without the geometry; the file itself
// is read whole); nullopt when the pack has none.
Result<std::optional<std::string>> ReadPackSection(const std::string& path, uint32_t type);

}  // namespace agnav::store
