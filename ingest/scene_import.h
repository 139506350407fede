// Mesh import: Assimp reads glb/gltf, obj+mtl, ply, dae (and whatever else it
// knows); the result is one SceneMesh in agnav's frame (metres, +Y up).
//
// Several files merge into one scene (robot worlds ship walls and floors
// separately). Node transforms and `scale` are applied, polygons are
// triangulated, zero-area triangles are dropped and counted, and textures
// are kept as their original encoded bytes (embedded glb images, or external
// files resolved against the mesh file's directory).
//
// Thread safety: ImportScene may run concurrently on different files.
#pragma once

#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "store/scene_mesh.h"

namespace agnav::ingest {

// The rotation taking a source up axis ("x", "-z", "+y", ...) to +Y:
// world = m * source.
struct UpRotation {
  float m[3][3];
};
UpRotation UpRotationOf(const std::string& up);
std::string CanonicalUp(const std::string& up);  // "+z" -> "z"

struct SceneImportOptions {
  // Up axis of the source as Assimp delivers it: "y" (glTF by spec, Collada
  // after Assimp applies its up_axis), "z" (MP3D .glb: rotated with
  // (x, y, z) -> (x, z, -y)), or any of -x, -y, -z, x (scans come in every
  // orientation); a leading + is allowed. A proper rotation takes it to +Y.
  std::string up = "y";
  double scale = 1.0;                   // source units -> metres, (0, inf)
  bool allow_missing_textures = false;  // true: a missing texture falls back to the base colour

  Status Validate() const;  // messages name the keys (up, scale, allow_missing_textures)
  Json ToJson() const;
  // Reads those keys from `reader`; the caller finishes it.
  static Result<SceneImportOptions> FromConfig(ConfigReader* reader);
};

struct SceneImportReport {
  std::vector<std::string> warnings;
  uint64_t non_triangle_primitives_dropped = 0;  // points and lines
};

// Canonical text of the options: part of a scene's re-ingest identity.
// (Frozen: stored in dataset.sqlite, so changing it re-ingests every scene.)
std::string OptionsKey(const SceneImportOptions& options);

// Imports and merges `files`. Errors name the file (and mesh) at fault:
// unreadable/corrupt files, NaN/Inf vertices, missing textures.
Result<SceneMesh> ImportScene(const std::vector<std::string>& files,
                              const SceneImportOptions& options, SceneImportReport* report);

// SHA-256 identity of a scene's inputs: mesh files then dependency files, in order.
Result<std::string> SourceSha256(const std::vector<std::string>& files,
                                 const std::vector<std::string>& dependencies);

// The Assimp post-processing flags ImportScene uses (benchmarks time the same import).
unsigned AssimpImportFlags();

}  // namespace agnav::ingest
