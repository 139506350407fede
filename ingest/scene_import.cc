#include "ingest/scene_import.h"

#include <assimp/GltfMaterial.h>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <sstream>

#include "base/file.h"
#include "base/log.h"
#include "base/png.h"
#include "base/sha256.h"
#include "base/utf8.h"
#include "ingest/mesh_precheck.h"

namespace agnav::ingest {
namespace {

namespace fs = std::filesystem;

std::string MimeFromExtension(std::string ext) {
  ext = AsciiLower(std::move(ext));
  if (!ext.empty() && ext[0] == '.') ext = ext.substr(1);
  if (ext == "png") return "image/png";
  if (ext == "jpg" || ext == "jpeg") return "image/jpeg";
  if (ext == "bmp") return "image/bmp";
  if (ext == "tga") return "image/x-tga";
  if (ext == "ktx2") return "image/ktx2";
  if (ext == "webp") return "image/webp";
  return "application/octet-stream";
}

bool IsGltf(const std::string& path) {
  const std::string ext = AsciiLower(fs::path(path).extension().string());
  return ext == ".glb" || ext == ".gltf";
}

TextureWrap WrapOf(aiTextureMapMode mode) {
  switch (mode) {
    case aiTextureMapMode_Wrap:
      return TextureWrap::kRepeat;
    case aiTextureMapMode_Mirror:
      return TextureWrap::kMirroredRepeat;
    default:  // clamp, decal (no GL equivalent: Magnum clamps it) and unknown values
      return TextureWrap::kClampToEdge;
  }
}

// How habitat-sim 0.1.7 samples a material's texture, from what Assimp read:
// Magnum's glTF importer takes the sampler (none: repeat, trilinear); its
// Assimp importer takes the mapping mode (none given: clamp to edge) and
// always filters trilinearly. Assimp's glTF importer stores a sampler's
// filters as their GL enum values.
Sampler SamplerOf(const aiMaterial* mat, aiTextureType type, bool gltf) {
  Sampler s;
  const TextureWrap fallback = gltf ? TextureWrap::kRepeat : TextureWrap::kClampToEdge;
  int mode = 0;
  s.wrap_u = mat->Get(AI_MATKEY_MAPPINGMODE_U(type, 0), mode) == AI_SUCCESS
                 ? WrapOf(static_cast<aiTextureMapMode>(mode))
                 : fallback;
  s.wrap_v = mat->Get(AI_MATKEY_MAPPINGMODE_V(type, 0), mode) == AI_SUCCESS
                 ? WrapOf(static_cast<aiTextureMapMode>(mode))
                 : fallback;
  if (!gltf) return s;
  int filter = 0;
  if (mat->Get(AI_MATKEY_GLTF_MAPPINGFILTER_MAG(type, 0), filter) == AI_SUCCESS) {
    s.mag = filter == 0x2600 ? TextureFilter::kNearest : TextureFilter::kLinear;  // GL_NEAREST
  }
  if (mat->Get(AI_MATKEY_GLTF_MAPPINGFILTER_MIN(type, 0), filter) == AI_SUCCESS) {
    switch (filter) {
      case 0x2600:  // GL_NEAREST
        s.min = TextureFilter::kNearest, s.mip = MipFilter::kNone;
        break;
      case 0x2601:  // GL_LINEAR
        s.min = TextureFilter::kLinear, s.mip = MipFilter::kNone;
        break;
      case 0x2700:  // GL_NEAREST_MIPMAP_NEAREST
        s.min = TextureFilter::kNearest, s.mip = MipFilter::kNearest;
        break;
      case 0x2701:  // GL_LINEAR_MIPMAP_NEAREST
        s.min = TextureFilter::kLinear, s.mip = MipFilter::kNearest;
        break;
      case 0x2702:  // GL_NEAREST_MIPMAP_LINEAR
        s.min = TextureFilter::kNearest, s.mip = MipFilter::kLinear;
        break;
      default:  // GL_LINEAR_MIPMAP_LINEAR, and none given
        break;
    }
  }
  return s;
}

// What habitat-sim 0.1.7's flat shader draws for an untextured material:
// its ambient colour, which glTF does not have (black); Magnum's Assimp
// importer reads a white ambient without an ambient texture as black
// (Assimp forces white for some formats).
std::array<float, 4> AmbientOf(const aiMaterial* mat, bool gltf) {
  aiColor4D a(0, 0, 0, 1);
  if (gltf || mat->Get(AI_MATKEY_COLOR_AMBIENT, a) != AI_SUCCESS) return {0, 0, 0, 1};
  aiString ambient_texture;
  if (a.r == 1 && a.g == 1 && a.b == 1 &&
      mat->GetTexture(aiTextureType_AMBIENT, 0, &ambient_texture) != AI_SUCCESS) {
    return {0, 0, 0, 1};
  }
  return {a.r, a.g, a.b, 1};
}

// Detects glTF files that use KHR_texture_basisu (HM3D *.basis.glb), whose
// textures Assimp 5.2.5 drops silently.
bool UsesBasisTextures(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  if (ext != ".glb" && ext != ".gltf") return false;
  auto bytes = ReadFile(path);
  if (!bytes.ok()) return false;
  // The JSON chunk comes first in a .glb; search its first megabyte.
  size_t n = std::min<size_t>(bytes->size(), 1 << 20);
  return std::string_view(bytes->data(), n).find("KHR_texture_basisu") != std::string_view::npos;
}

class Builder {
 public:
  Builder(const SceneImportOptions& options, SceneImportReport* report, SceneMesh* out)
      : options_(options), report_(report), out_(out) {}

  Status AddFile(const std::string& path) {
    if (!FileExists(path)) return Status::NotFound(path + ": mesh file not found");
    RETURN_IF_ERROR(PrecheckMeshFile(path));
    if (UsesBasisTextures(path)) {
      std::string msg = path +
                        ": uses KHR_texture_basisu (Basis Universal) textures, which Assimp "
                        "5.2.5 cannot decode";
      if (!options_.allow_missing_textures) {
        return Status::Unsupported(msg +
                                   "; convert them (e.g. to PNG) or pass "
                                   "--allow-missing-textures to ingest base colours only");
      }
      Warn(msg + "; falling back to base colours");
    }
    Assimp::Importer importer;
    // Keep every primitive; we drop and count degenerate triangles ourselves.
    importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, 0);
    const aiScene* scene = importer.ReadFile(path, AssimpImportFlags());
    if (scene == nullptr || scene->mRootNode == nullptr) {
      return Status::InvalidArgument(path + ": cannot import mesh: " + importer.GetErrorString());
    }
    if (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) {
      return Status::InvalidArgument(path + ": Assimp reports an incomplete scene (corrupt file?)");
    }
    path_ = path;
    scene_ = scene;
    material_base_ = static_cast<uint32_t>(out_->materials.size());
    RETURN_IF_ERROR(AddMaterials());
    RETURN_IF_ERROR(AddNode(scene->mRootNode, aiMatrix4x4()));
    scene_ = nullptr;
    return Status::Ok();
  }

  // Fills the per-vertex arrays that only some files provided.
  void Finish(uint64_t* degenerate) {
    *degenerate = degenerate_;
    if (!any_uvs_) out_->uvs.clear();
    if (!any_colors_) out_->colors.clear();
  }

  std::vector<std::string> dependencies;

 private:
  void Warn(const std::string& msg) {
    log::Warn("{}", msg);
    if (report_) report_->warnings.push_back(msg);
  }

  Result<int32_t> AddTexture(const aiMaterial* mat, aiTextureType type) {
    aiString tex_path;
    if (mat->GetTexture(type, 0, &tex_path) != AI_SUCCESS) return -1;
    std::string ref = tex_path.C_Str();
    if (ref.empty()) return -1;
    // Embedded: "*N" or a name the scene's texture list carries.
    auto [embedded, embedded_index] = scene_->GetEmbeddedTextureAndIndex(ref.c_str());
    std::string key;
    Texture tex;
    if (embedded != nullptr) {
      key = path_ + "#embedded:" + std::to_string(embedded_index);
      if (auto it = texture_index_.find(key); it != texture_index_.end()) return it->second;
      tex.name = "embedded:" + std::to_string(embedded_index);
      if (embedded->mHeight == 0) {
        const uint8_t* p = reinterpret_cast<const uint8_t*>(embedded->pcData);
        tex.bytes.assign(p, p + embedded->mWidth);
        tex.mime = MimeFromExtension(embedded->achFormatHint);
      } else {
        // Uncompressed ARGB8888 texels: encode once as PNG so the pack holds a file format.
        std::vector<uint8_t> rgba(size_t(embedded->mWidth) * embedded->mHeight * 4);
        for (size_t i = 0; i < size_t(embedded->mWidth) * embedded->mHeight; ++i) {
          const aiTexel& t = embedded->pcData[i];
          rgba[4 * i] = t.r;
          rgba[4 * i + 1] = t.g;
          rgba[4 * i + 2] = t.b;
          rgba[4 * i + 3] = t.a;
        }
        ASSIGN_OR_RETURN(tex.bytes,
                         EncodePng({int(embedded->mWidth), int(embedded->mHeight), 4, 8}, rgba));
        tex.mime = "image/png";
      }
    } else {
      std::string rel = ref;
      for (char& c : rel)
        if (c == '\\') c = '/';
      fs::path resolved =
          fs::path(rel).is_absolute() ? fs::path(rel) : fs::path(path_).parent_path() / rel;
      key = resolved.lexically_normal().string();
      if (auto it = texture_index_.find(key); it != texture_index_.end()) return it->second;
      auto bytes = ReadFile(key);
      if (!bytes.ok()) {
        std::string msg = path_ + ": material '" + mat->GetName().C_Str() + "': texture file '" +
                          ref + "' not found (looked for " + key + ")";
        if (!options_.allow_missing_textures) {
          return Status::NotFound(msg + "; pass --allow-missing-textures to use the base colour");
        }
        Warn(msg + "; using the base colour");
        texture_index_[key] = -1;
        return -1;
      }
      tex.name = fs::path(key).filename().string();
      tex.bytes.assign(bytes->begin(), bytes->end());
      tex.mime = MimeFromExtension(fs::path(key).extension().string());
      dependencies.push_back(key);
    }
    int32_t index = static_cast<int32_t>(out_->textures.size());
    out_->textures.push_back(std::move(tex));
    texture_index_[key] = index;
    return index;
  }

  Status AddMaterials() {
    for (unsigned i = 0; i < scene_->mNumMaterials; ++i) {
      const aiMaterial* mat = scene_->mMaterials[i];
      Material m;
      m.name = mat->GetName().C_Str();
      aiColor4D c(1, 1, 1, 1);
      if (mat->Get(AI_MATKEY_BASE_COLOR, c) != AI_SUCCESS) {
        aiColor3D d(1, 1, 1);
        if (mat->Get(AI_MATKEY_COLOR_DIFFUSE, d) == AI_SUCCESS) c = aiColor4D(d.r, d.g, d.b, 1);
        float opacity = 1;
        if (mat->Get(AI_MATKEY_OPACITY, opacity) == AI_SUCCESS) c.a = opacity;
      }
      m.base_color = {c.r, c.g, c.b, c.a};
      aiTextureType used = aiTextureType_BASE_COLOR;
      ASSIGN_OR_RETURN(int32_t tex, AddTexture(mat, used));
      if (tex < 0) {
        used = aiTextureType_DIFFUSE;
        ASSIGN_OR_RETURN(tex, AddTexture(mat, used));
      }
      m.texture = tex;
      const bool gltf = IsGltf(path_);
      if (tex >= 0) m.sampler = SamplerOf(mat, used, gltf);
      m.ambient_color = AmbientOf(mat, gltf);
      out_->materials.push_back(std::move(m));
    }
    if (scene_->mNumMaterials == 0) out_->materials.push_back(Material{"default"});
    return Status::Ok();
  }

  Status AddNode(const aiNode* node, const aiMatrix4x4& parent) {
    aiMatrix4x4 world = parent * node->mTransformation;
    for (unsigned i = 0; i < node->mNumMeshes; ++i) {
      RETURN_IF_ERROR(AddMesh(scene_->mMeshes[node->mMeshes[i]], world));
    }
    for (unsigned i = 0; i < node->mNumChildren; ++i) {
      RETURN_IF_ERROR(AddNode(node->mChildren[i], world));
    }
    return Status::Ok();
  }

  Status AddMesh(const aiMesh* mesh, const aiMatrix4x4& world) {
    if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) {
      if (report_) report_->non_triangle_primitives_dropped += mesh->mNumFaces;
      return Status::Ok();
    }
    const uint32_t base = static_cast<uint32_t>(out_->vertex_count());
    const UpRotation up = UpRotationOf(options_.up);
    const float s = static_cast<float>(options_.scale);
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      aiVector3D p = world * mesh->mVertices[v];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        return Status::InvalidArgument(path_ + ": mesh '" + mesh->mName.C_Str() + "': vertex " +
                                       std::to_string(v) + " is NaN or infinite");
      }
      p *= s;
      const float src[3] = {p.x, p.y, p.z};
      for (int r = 0; r < 3; ++r) {
        out_->positions.push_back(up.m[r][0] * src[0] + up.m[r][1] * src[1] + up.m[r][2] * src[2]);
      }
    }
    if (mesh->HasTextureCoords(0)) {
      if (!any_uvs_) out_->uvs.assign(2 * base, 0.0f);
      any_uvs_ = true;
      for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
        out_->uvs.push_back(mesh->mTextureCoords[0][v].x);
        out_->uvs.push_back(mesh->mTextureCoords[0][v].y);
      }
    } else if (any_uvs_) {
      out_->uvs.resize(out_->uvs.size() + 2 * mesh->mNumVertices, 0.0f);
    }
    if (mesh->HasVertexColors(0)) {
      if (!any_colors_) out_->colors.assign(4 * base, 255);
      any_colors_ = true;
      for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
        const aiColor4D& c = mesh->mColors[0][v];
        for (float x : {c.r, c.g, c.b, c.a}) {
          out_->colors.push_back(
              static_cast<uint8_t>(std::lround(std::clamp(x, 0.0f, 1.0f) * 255)));
        }
      }
    } else if (any_colors_) {
      out_->colors.resize(out_->colors.size() + 4 * mesh->mNumVertices, 255);
    }
    uint32_t material =
        material_base_ + std::min(mesh->mMaterialIndex, std::max(1u, scene_->mNumMaterials) - 1);
    const float* pos = out_->positions.data();
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) {
        if (report_) report_->non_triangle_primitives_dropped++;
        continue;
      }
      uint32_t a = base + face.mIndices[0], b = base + face.mIndices[1],
               c = base + face.mIndices[2];
      if (IsDegenerate(pos, a, b, c)) {
        degenerate_++;
        continue;
      }
      out_->indices.insert(out_->indices.end(), {a, b, c});
      out_->material_ids.push_back(material);
    }
    return Status::Ok();
  }

  static bool IsDegenerate(const float* p, uint32_t a, uint32_t b, uint32_t c) {
    if (a == b || b == c || a == c) return true;
    double e1[3], e2[3];
    for (int k = 0; k < 3; ++k) {
      e1[k] = double(p[3 * b + k]) - p[3 * a + k];
      e2[k] = double(p[3 * c + k]) - p[3 * a + k];
    }
    double cx = e1[1] * e2[2] - e1[2] * e2[1];
    double cy = e1[2] * e2[0] - e1[0] * e2[2];
    double cz = e1[0] * e2[1] - e1[1] * e2[0];
    return cx * cx + cy * cy + cz * cz == 0.0;  // exactly zero area
  }

  const SceneImportOptions& options_;
  SceneImportReport* report_;
  SceneMesh* out_;
  const aiScene* scene_ = nullptr;
  std::string path_;
  uint32_t material_base_ = 0;
  std::map<std::string, int32_t> texture_index_;
  bool any_uvs_ = false, any_colors_ = false;
  uint64_t degenerate_ = 0;
};

}  // namespace

unsigned AssimpImportFlags() {
  return aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType;
}

std::string OptionsKey(const SceneImportOptions& o) {
  std::ostringstream s;
  s.precision(17);
  s << "up=" << CanonicalUp(o.up) << ";scale=" << o.scale
    << ";allow_missing_textures=" << (o.allow_missing_textures ? 1 : 0) << ";importer=1";
  return s.str();
}

UpRotation UpRotationOf(const std::string& up) {
  // Proper rotations (determinant +1, so windings keep their sense) taking
  // the named source axis to +Y. +z is MP3D's: (x, y, z) -> (x, z, -y).
  const std::string a = CanonicalUp(up);
  if (a == "z") return {{{1, 0, 0}, {0, 0, 1}, {0, -1, 0}}};
  if (a == "-z") return {{{1, 0, 0}, {0, 0, -1}, {0, 1, 0}}};
  if (a == "-y") return {{{1, 0, 0}, {0, -1, 0}, {0, 0, -1}}};
  if (a == "x") return {{{0, -1, 0}, {1, 0, 0}, {0, 0, 1}}};
  if (a == "-x") return {{{0, 1, 0}, {-1, 0, 0}, {0, 0, 1}}};
  return {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
}

std::string CanonicalUp(const std::string& up) {
  return up.size() == 2 && up[0] == '+' ? up.substr(1) : up;
}

Status SceneImportOptions::Validate() const {
  static const char* kAxes[] = {"x", "y", "z", "+x", "+y", "+z", "-x", "-y", "-z"};
  if (std::find(std::begin(kAxes), std::end(kAxes), up) == std::end(kAxes)) {
    return Status::InvalidArgument("up must be one of x, y, z, -x, -y, -z (+ allowed), not '" + up +
                                   "'");
  }
  if (!(scale > 0) || !std::isfinite(scale)) {
    return Status::InvalidArgument("scale must be a positive number");
  }
  return Status::Ok();
}

Json SceneImportOptions::ToJson() const {
  return Json{{"up", up}, {"scale", scale}, {"allow_missing_textures", allow_missing_textures}};
}

Result<SceneImportOptions> SceneImportOptions::FromConfig(ConfigReader* r) {
  SceneImportOptions o;
  RETURN_IF_ERROR(r->Get("up", &o.up));
  RETURN_IF_ERROR(r->Get("scale", &o.scale));
  RETURN_IF_ERROR(r->Get("allow_missing_textures", &o.allow_missing_textures));
  RETURN_IF_ERROR(r->InContext(o.Validate()));
  return o;
}

Result<std::string> SourceSha256(const std::vector<std::string>& files,
                                 const std::vector<std::string>& dependencies) {
  Sha256 h;
  for (const auto* list : {&files, &dependencies}) {
    for (const std::string& f : *list) {
      ASSIGN_OR_RETURN(std::string one, Sha256File(f));
      h.Update(one + "\n");
    }
    h.Update("--\n");
  }
  return h.FinishHex();
}

Result<SceneMesh> ImportScene(const std::vector<std::string>& files,
                              const SceneImportOptions& options, SceneImportReport* report) {
  RETURN_IF_ERROR(options.Validate());
  if (files.empty()) return Status::InvalidArgument("no mesh files given");
  SceneMesh mesh;
  Builder builder(options, report, &mesh);
  uint64_t source_bytes = 0;
  for (const std::string& f : files) {
    RETURN_IF_ERROR(builder.AddFile(f));
    ASSIGN_OR_RETURN(uint64_t size, FileSize(f));
    source_bytes += size;
  }
  builder.Finish(&mesh.meta.degenerate_dropped);
  if (mesh.triangle_count() == 0) {
    std::string names;
    for (const auto& f : files) names += (names.empty() ? "" : ", ") + f;
    return Status::InvalidArgument(names + ": no triangles to ingest");
  }
  for (const std::string& d : builder.dependencies) {
    ASSIGN_OR_RETURN(uint64_t size, FileSize(d));
    source_bytes += size;
  }
  SceneMeta& meta = mesh.meta;
  meta.source_paths = files;
  meta.dependency_paths = builder.dependencies;
  ASSIGN_OR_RETURN(meta.source_sha256, SourceSha256(files, builder.dependencies));
  meta.up_axis = CanonicalUp(options.up);
  meta.unit_scale = options.scale;
  meta.source_bytes = source_bytes;
  meta.options_key = OptionsKey(options);
  float inf = std::numeric_limits<float>::infinity();
  meta.bounds_min = {inf, inf, inf};
  meta.bounds_max = {-inf, -inf, -inf};
  // Bounds over referenced vertices only (unreferenced ones do not render).
  for (uint32_t i : mesh.indices) {
    for (int k = 0; k < 3; ++k) {
      meta.bounds_min[k] = std::min(meta.bounds_min[k], mesh.positions[3 * i + k]);
      meta.bounds_max[k] = std::max(meta.bounds_max[k], mesh.positions[3 * i + k]);
    }
  }
  return mesh;
}

}  // namespace agnav::ingest
