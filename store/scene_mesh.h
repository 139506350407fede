// SceneMesh: the plain hand-off between ingest/ (which builds it from mesh
// files), the .agscene pack (which stores it) and render/ and nav/ (which
// read it). Everything is in agnav's world frame: metres, +Y up.
//
// Thread safety: a value; share const references freely.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace agnav {

// How a material's texture is sampled, as the source file's sampler says
// (glTF samplers; Assimp's mapping modes for the other formats). Stored enum
// values are frozen (docs/formats.md).
enum class TextureWrap : uint8_t { kRepeat = 0, kClampToEdge = 1, kMirroredRepeat = 2 };
enum class TextureFilter : uint8_t { kNearest = 0, kLinear = 1 };
enum class MipFilter : uint8_t { kNone = 0, kNearest = 1, kLinear = 2 };  // kNone: level 0 only

struct Sampler {
  TextureWrap wrap_u = TextureWrap::kRepeat, wrap_v = TextureWrap::kRepeat;
  TextureFilter mag = TextureFilter::kLinear;  // magnified (level of detail <= 0)
  TextureFilter min = TextureFilter::kLinear;  // minified, within a mip level
  MipFilter mip = MipFilter::kLinear;          // between mip levels
  // Trilinear filtering with the given wrap modes (what GPU renderers do by default).
  bool IsLinear() const {
    return mag == TextureFilter::kLinear && min == TextureFilter::kLinear &&
           mip == MipFilter::kLinear;
  }
  bool operator==(const Sampler&) const = default;
};

struct Material {
  std::string name;
  std::array<float, 4> base_color = {1, 1, 1, 1};  // linear RGBA multiplier in [0, 1]
  int32_t texture = -1;                            // index into SceneMesh::textures, -1 = none
  // The source's ambient colour as Habitat's importers read it (black where
  // the format has none, e.g. glTF; white read as black as Magnum does):
  // what habitat-sim 0.1.7 draws for an untextured material
  // (render.untextured: habitat).
  std::array<float, 4> ambient_color = {0, 0, 0, 1};
  Sampler sampler;  // how `texture` is sampled
  bool operator==(const Material&) const = default;
};

struct Texture {
  std::string name;            // source file name or "embedded:<i>"
  std::string mime;            // "image/png", "image/jpeg", ... (as the source had it)
  std::vector<uint8_t> bytes;  // the original encoded file, never re-encoded
  bool operator==(const Texture&) const = default;
};

struct SceneMeta {
  std::vector<std::string> source_paths;      // mesh files, as given on the command line
  std::vector<std::string> dependency_paths;  // external texture files the meshes referenced
  std::string source_sha256;  // SHA-256 over sources + dependencies (docs/formats.md)
  std::string up_axis = "y";  // up axis of the source: "y" or "z"
  double unit_scale = 1.0;    // source units -> metres
  std::array<float, 3> bounds_min = {0, 0, 0};  // metres, agnav frame
  std::array<float, 3> bounds_max = {0, 0, 0};
  uint64_t degenerate_dropped = 0;  // zero-area triangles removed at ingest
  uint64_t source_bytes = 0;
  std::string options_key;  // canonical ingest options; part of re-ingest identity
  bool operator==(const SceneMeta&) const = default;
};

struct SceneMesh {
  std::vector<float> positions;        // 3 per vertex, metres
  std::vector<uint32_t> indices;       // 3 per triangle, counter-clockwise front faces
  std::vector<float> uvs;              // 2 per vertex or empty; OpenGL convention (v = 0 at the
                                       // bottom image row), wrapped as the material's sampler says
  std::vector<uint8_t> colors;         // 4 (RGBA) per vertex or empty
  std::vector<uint32_t> material_ids;  // 1 per triangle, index into materials
  std::vector<Material> materials;
  std::vector<Texture> textures;
  SceneMeta meta;

  size_t vertex_count() const { return positions.size() / 3; }
  size_t triangle_count() const { return indices.size() / 3; }
  bool operator==(const SceneMesh&) const = default;
};

}  // namespace agnav
