#include "tests/render/gl_reference.h"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>  // GL/gl.h, which GL/glext.h needs first

#include <GL/glext.h>
#include <assimp/GltfMaterial.h>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <stb/stb_image.h>

#include <assimp/Importer.hpp>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>

namespace glref {
namespace {

constexpr double kNear = 0.01, kFar = 1000.0;  // habitat-sim's sensor defaults

const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec2 uv;
layout(location = 2) in vec4 color;
uniform mat4 view;
uniform mat4 projection;
out vec2 v_uv;
out vec4 v_color;
out float v_depth;
void main() {
  vec4 eye = view * vec4(position, 1.0);
  v_depth = -eye.z;
  v_uv = uv;
  v_color = color;
  gl_Position = projection * eye;
}
)";

const char* kFragmentShader = R"(#version 330 core
in vec2 v_uv;
in vec4 v_color;
in float v_depth;
uniform sampler2D tex;
uniform int textured;
uniform int vertex_colored;
uniform vec4 flat_color;
uniform int material;
layout(location = 0) out vec4 out_rgb;
layout(location = 1) out float out_depth;
layout(location = 2) out int out_material;
void main() {
  vec4 c = textured != 0 ? texture(tex, v_uv) : flat_color;
  if (textured == 0 && vertex_colored != 0) c *= v_color;
  out_rgb = vec4(c.rgb, 1.0);
  out_depth = v_depth;
  out_material = material;
}
)";

struct Material {
  GLuint texture = 0;  // 0 = untextured
  float flat[4] = {0, 0, 0, 1};
  bool vertex_colored = false;
  GLuint ibo = 0;
  GLsizei index_count = 0;
};

bool IsGltf(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".glb" || ext == ".gltf";
}

GLint GlWrap(int assimp_mode) {
  switch (assimp_mode) {
    case aiTextureMapMode_Wrap:
      return GL_REPEAT;
    case aiTextureMapMode_Mirror:
      return GL_MIRRORED_REPEAT;
    default:
      return GL_CLAMP_TO_EDGE;
  }
}

}  // namespace

struct Reference::Gl {
  OSMesaContext context = nullptr;
  std::vector<uint8_t> dummy = std::vector<uint8_t>(4);
  GLuint program = 0, vao = 0, vbo = 0;
  std::vector<Material> materials;
  ~Gl() {
    if (!context) return;
    for (Material& m : materials) {
      if (m.texture) glDeleteTextures(1, &m.texture);
      if (m.ibo) glDeleteBuffers(1, &m.ibo);
    }
    glDeleteBuffers(1, &vbo);
    glDeleteVertexArrays(1, &vao);
    glDeleteProgram(program);
    OSMesaDestroyContext(context);
  }
};

namespace {

bool Compile(GLuint program, GLenum type, const char* source, std::string* error) {
  GLuint shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(shader, sizeof log, nullptr, log);
    *error = std::string("shader: ") + log;
    return false;
  }
  glAttachShader(program, shader);
  glDeleteShader(shader);
  return true;
}

// The texture of `mat` as habitat-sim 0.1.7 sets it up: the image, its
// importer's sampler, a full mip chain. 0 when the material has none.
GLuint LoadTexture(const aiScene* scene, const aiMaterial* mat, const std::string& mesh_file,
                   std::string* error) {
  aiTextureType type = aiTextureType_BASE_COLOR;
  aiString ref;
  if (mat->GetTexture(type, 0, &ref) != AI_SUCCESS || ref.length == 0) {
    type = aiTextureType_DIFFUSE;
    if (mat->GetTexture(type, 0, &ref) != AI_SUCCESS || ref.length == 0) return 0;
  }
  std::vector<uint8_t> bytes;
  if (const aiTexture* embedded = scene->GetEmbeddedTexture(ref.C_Str())) {
    if (embedded->mHeight != 0) {
      *error = "uncompressed embedded textures are not supported by the reference";
      return 0;
    }
    const auto* p = reinterpret_cast<const uint8_t*>(embedded->pcData);
    bytes.assign(p, p + embedded->mWidth);
  } else {
    std::filesystem::path file = std::filesystem::path(mesh_file).parent_path() / ref.C_Str();
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  int w = 0, h = 0, n = 0;
  stbi_uc* px = stbi_load_from_memory(bytes.data(), static_cast<int>(bytes.size()), &w, &h, &n, 4);
  if (!px) {
    *error = std::string("texture '") + ref.C_Str() + "' does not decode";
    return 0;
  }
  // GL's first row is t = 0, the image's bottom (Assimp's v = 0).
  std::vector<uint8_t> flipped(size_t(w) * h * 4);
  for (int y = 0; y < h; ++y)
    std::memcpy(&flipped[size_t(h - 1 - y) * w * 4], px + size_t(y) * w * 4, size_t(w) * 4);
  stbi_image_free(px);
  GLuint tex = 0;
  glGenTextures(1, &tex);
  glBindTexture(GL_TEXTURE_2D, tex);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, flipped.data());
  glGenerateMipmap(GL_TEXTURE_2D);
  const bool gltf = IsGltf(mesh_file);
  int mode = 0;
  GLint wrap_s = gltf ? GL_REPEAT : GL_CLAMP_TO_EDGE, wrap_t = wrap_s;
  if (mat->Get(AI_MATKEY_MAPPINGMODE_U(type, 0), mode) == AI_SUCCESS) wrap_s = GlWrap(mode);
  if (mat->Get(AI_MATKEY_MAPPINGMODE_V(type, 0), mode) == AI_SUCCESS) wrap_t = GlWrap(mode);
  GLint mag = GL_LINEAR, min = GL_LINEAR_MIPMAP_LINEAR;
  int filter = 0;
  if (gltf && mat->Get(AI_MATKEY_GLTF_MAPPINGFILTER_MAG(type, 0), filter) == AI_SUCCESS &&
      (filter == GL_NEAREST || filter == GL_LINEAR)) {
    mag = filter;
  }
  if (gltf && mat->Get(AI_MATKEY_GLTF_MAPPINGFILTER_MIN(type, 0), filter) == AI_SUCCESS &&
      filter >= GL_NEAREST && filter <= GL_LINEAR_MIPMAP_LINEAR && filter != 0) {
    min = filter;
  }
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, wrap_s);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, wrap_t);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, mag);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, min);
  return tex;
}

// The flat colour of an untextured material: habitat's ambient rule, or
// the base colour (x vertex colour).
void FlatColor(const aiMaterial* mat, bool gltf, const Options& options, float out[4]) {
  out[0] = out[1] = out[2] = 0;
  out[3] = 1;
  if (options.untextured_ambient) {
    aiColor4D a;
    if (gltf || mat->Get(AI_MATKEY_COLOR_AMBIENT, a) != AI_SUCCESS) return;
    aiString t;
    if (a.r == 1 && a.g == 1 && a.b == 1 &&
        mat->GetTexture(aiTextureType_AMBIENT, 0, &t) != AI_SUCCESS)
      return;
    out[0] = a.r, out[1] = a.g, out[2] = a.b;
    return;
  }
  aiColor4D c(1, 1, 1, 1);
  if (mat->Get(AI_MATKEY_BASE_COLOR, c) != AI_SUCCESS) {
    aiColor3D d(1, 1, 1);
    if (mat->Get(AI_MATKEY_COLOR_DIFFUSE, d) == AI_SUCCESS) c = aiColor4D(d.r, d.g, d.b, 1);
  }
  out[0] = c.r, out[1] = c.g, out[2] = c.b;
}

struct Vertices {
  std::vector<float> data;                          // x y z u v r g b a
  std::map<unsigned, std::vector<uint32_t>> index;  // by material
  std::vector<bool> colored;                        // by material: some mesh had vertex colours
};

void AddNode(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent, bool z_up,
             Vertices* out) {
  const aiMatrix4x4 world = parent * node->mTransformation;
  for (unsigned k = 0; k < node->mNumMeshes; ++k) {
    const aiMesh* mesh = scene->mMeshes[node->mMeshes[k]];
    if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    const uint32_t base = static_cast<uint32_t>(out->data.size() / 9);
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D p = world * mesh->mVertices[v];
      const float xyz[3] = {p.x, z_up ? p.z : p.y, z_up ? -p.y : p.z};
      out->data.insert(out->data.end(), xyz, xyz + 3);
      const bool has_uv = mesh->HasTextureCoords(0);
      out->data.push_back(has_uv ? mesh->mTextureCoords[0][v].x : 0.0f);
      out->data.push_back(has_uv ? mesh->mTextureCoords[0][v].y : 0.0f);
      const aiColor4D c = mesh->HasVertexColors(0) ? mesh->mColors[0][v] : aiColor4D(1, 1, 1, 1);
      const float rgba[4] = {c.r, c.g, c.b, c.a};
      out->data.insert(out->data.end(), rgba, rgba + 4);
    }
    if (mesh->HasVertexColors(0)) out->colored[mesh->mMaterialIndex] = true;
    std::vector<uint32_t>& idx = out->index[mesh->mMaterialIndex];
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      if (mesh->mFaces[f].mNumIndices != 3) continue;
      for (int c = 0; c < 3; ++c) idx.push_back(base + mesh->mFaces[f].mIndices[c]);
    }
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c)
    AddNode(scene, node->mChildren[c], world, z_up, out);
}

bool MakeContext(Reference::Gl* gl, std::string* error);

}  // namespace

Reference::Reference(std::unique_ptr<Gl> gl) : gl_(std::move(gl)) {}
Reference::~Reference() = default;

std::unique_ptr<Reference> Reference::Load(const std::string& mesh_file, const Options& options,
                                           std::string* error) {
  Assimp::Importer importer;
  const aiScene* scene =
      importer.ReadFile(mesh_file, aiProcess_Triangulate | aiProcess_SortByPType);
  if (!scene || !scene->mRootNode) {
    *error = mesh_file + ": " + importer.GetErrorString();
    return nullptr;
  }
  auto gl = std::make_unique<Gl>();
  if (!MakeContext(gl.get(), error)) return nullptr;
  Vertices v;
  v.colored.assign(scene->mNumMaterials + 1, false);
  AddNode(scene, scene->mRootNode, aiMatrix4x4(), options.up == "z", &v);
  glGenVertexArrays(1, &gl->vao);
  glBindVertexArray(gl->vao);
  glGenBuffers(1, &gl->vbo);
  glBindBuffer(GL_ARRAY_BUFFER, gl->vbo);
  glBufferData(GL_ARRAY_BUFFER, v.data.size() * 4, v.data.data(), GL_STATIC_DRAW);
  for (GLuint a = 0; a < 3; ++a) glEnableVertexAttribArray(a);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 36, reinterpret_cast<void*>(0));
  glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, 36, reinterpret_cast<void*>(12));
  glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, 36, reinterpret_cast<void*>(20));
  gl->materials.resize(std::max(1u, scene->mNumMaterials));
  for (unsigned i = 0; i < scene->mNumMaterials; ++i) {
    Material& m = gl->materials[i];
    m.texture = LoadTexture(scene, scene->mMaterials[i], mesh_file, error);
    if (!error->empty()) return nullptr;
    FlatColor(scene->mMaterials[i], IsGltf(mesh_file), options, m.flat);
    m.vertex_colored = !options.untextured_ambient && v.colored[i];
  }
  for (const auto& [mat, idx] : v.index) {
    Material& m = gl->materials[std::min<size_t>(mat, gl->materials.size() - 1)];
    glGenBuffers(1, &m.ibo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m.ibo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, idx.size() * 4, idx.data(), GL_STATIC_DRAW);
    m.index_count = static_cast<GLsizei>(idx.size());
  }
  return std::unique_ptr<Reference>(new Reference(std::move(gl)));
}

namespace {

bool MakeContext(Reference::Gl* gl, std::string* error) {
  // llvmpipe's float (SoA) texture path: a GPU's filtering without the
  // 8-bit shortcuts of its AoS path.
  setenv("GALLIVM_PERF", "no_aos_sampling", 0);  // unless the environment says otherwise
  const int attribs[] = {OSMESA_FORMAT,
                         OSMESA_RGBA,
                         OSMESA_DEPTH_BITS,
                         24,
                         OSMESA_PROFILE,
                         OSMESA_CORE_PROFILE,
                         OSMESA_CONTEXT_MAJOR_VERSION,
                         3,
                         OSMESA_CONTEXT_MINOR_VERSION,
                         3,
                         0};
  gl->context = OSMesaCreateContextAttribs(attribs, nullptr);
  if (!gl->context) {
    *error = "OSMesa cannot create a GL 3.3 core context";
    return false;
  }
  if (!OSMesaMakeCurrent(gl->context, gl->dummy.data(), GL_UNSIGNED_BYTE, 1, 1)) {
    *error = "OSMesaMakeCurrent failed";
    return false;
  }
  gl->program = glCreateProgram();
  if (!Compile(gl->program, GL_VERTEX_SHADER, kVertexShader, error) ||
      !Compile(gl->program, GL_FRAGMENT_SHADER, kFragmentShader, error)) {
    return false;
  }
  glLinkProgram(gl->program);
  GLint ok = 0;
  glGetProgramiv(gl->program, GL_LINK_STATUS, &ok);
  if (!ok) {
    *error = "shader program does not link";
    return false;
  }
  return true;
}

// Column-major 4 x 4 matrices, as GL takes them.
void ViewMatrix(const Camera& c, float m[16]) {
  // world -> camera: the inverse of (translate(position) * rotate_y(yaw)).
  const double cs = std::cos(c.yaw), sn = std::sin(c.yaw);
  const double r[3][3] = {{cs, 0, -sn}, {0, 1, 0}, {sn, 0, cs}};  // rotate_y(yaw) transposed
  std::memset(m, 0, 16 * sizeof(float));
  for (int i = 0; i < 3; ++i) {
    double t = 0;
    for (int j = 0; j < 3; ++j) {
      m[4 * j + i] = static_cast<float>(r[i][j]);
      t -= r[i][j] * c.position[j];
    }
    m[12 + i] = static_cast<float>(t);
  }
  m[15] = 1;
}

void ProjectionMatrix(const Camera& c, float m[16]) {
  const double tx = std::tan(c.hfov_deg * M_PI / 360.0);
  const double ty = tx * c.height / c.width;  // square pixels
  std::memset(m, 0, 16 * sizeof(float));
  m[0] = static_cast<float>(1 / tx);
  m[5] = static_cast<float>(1 / ty);
  m[10] = static_cast<float>(-(kFar + kNear) / (kFar - kNear));
  m[11] = -1;
  m[14] = static_cast<float>(-2 * kFar * kNear / (kFar - kNear));
}

// Rows of a w x h framebuffer read bottom-up, reordered top to bottom.
template <typename T>
void FlipRows(std::vector<T>* v, int w, int h, int channels) {
  const size_t row = size_t(w) * channels;
  for (int y = 0; y < h / 2; ++y)
    std::swap_ranges(v->begin() + y * row, v->begin() + (y + 1) * row,
                     v->begin() + (h - 1 - y) * row);
}

}  // namespace

Image Reference::Render(const Camera& camera, double max_depth_m) {
  const int w = camera.width, h = camera.height;
  OSMesaMakeCurrent(gl_->context, gl_->dummy.data(), GL_UNSIGNED_BYTE, 1, 1);
  GLuint fbo = 0, rb[4] = {0, 0, 0, 0};
  glGenFramebuffers(1, &fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glGenRenderbuffers(4, rb);
  const GLenum formats[4] = {GL_RGBA8, GL_R32F, GL_R32I, GL_DEPTH_COMPONENT32F};
  const GLenum attachments[4] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2,
                                 GL_DEPTH_ATTACHMENT};
  for (int i = 0; i < 4; ++i) {
    glBindRenderbuffer(GL_RENDERBUFFER, rb[i]);
    glRenderbufferStorage(GL_RENDERBUFFER, formats[i], w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, attachments[i], GL_RENDERBUFFER, rb[i]);
  }
  glDrawBuffers(3, attachments);
  glViewport(0, 0, w, h);
  const GLfloat zero4[4] = {0, 0, 0, 0};
  const GLint izero[4] = {0, 0, 0, 0};
  glClearBufferfv(GL_COLOR, 0, zero4);
  glClearBufferfv(GL_COLOR, 1, zero4);
  glClearBufferiv(GL_COLOR, 2, izero);
  glClearDepth(1.0);
  glClear(GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);
  glUseProgram(gl_->program);
  float view[16], proj[16];
  ViewMatrix(camera, view);
  ProjectionMatrix(camera, proj);
  glUniformMatrix4fv(glGetUniformLocation(gl_->program, "view"), 1, GL_FALSE, view);
  glUniformMatrix4fv(glGetUniformLocation(gl_->program, "projection"), 1, GL_FALSE, proj);
  glUniform1i(glGetUniformLocation(gl_->program, "tex"), 0);
  glBindVertexArray(gl_->vao);
  for (size_t i = 0; i < gl_->materials.size(); ++i) {
    const Material& m = gl_->materials[i];
    if (m.index_count == 0) continue;
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, m.texture);
    glUniform1i(glGetUniformLocation(gl_->program, "textured"), m.texture != 0);
    glUniform1i(glGetUniformLocation(gl_->program, "vertex_colored"), m.vertex_colored);
    glUniform4fv(glGetUniformLocation(gl_->program, "flat_color"), 1, m.flat);
    glUniform1i(glGetUniformLocation(gl_->program, "material"), static_cast<GLint>(i + 1));
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m.ibo);
    glDrawElements(GL_TRIANGLES, m.index_count, GL_UNSIGNED_INT, nullptr);
  }
  Image out;
  out.width = w;
  out.height = h;
  std::vector<uint8_t> rgba(size_t(w) * h * 4);
  out.depth.resize(size_t(w) * h);
  out.material.resize(size_t(w) * h);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  glReadBuffer(GL_COLOR_ATTACHMENT1);
  glReadPixels(0, 0, w, h, GL_RED, GL_FLOAT, out.depth.data());
  glReadBuffer(GL_COLOR_ATTACHMENT2);
  glReadPixels(0, 0, w, h, GL_RED_INTEGER, GL_INT, out.material.data());
  FlipRows(&rgba, w, h, 4);
  FlipRows(&out.depth, w, h, 1);
  FlipRows(&out.material, w, h, 1);
  out.rgb.resize(size_t(w) * h * 3);
  for (size_t p = 0; p < size_t(w) * h; ++p) {
    for (int c = 0; c < 3; ++c) out.rgb[3 * p + c] = rgba[4 * p + c];
    out.depth[p] =
        out.material[p] == 0 ? 0.0f : std::min(out.depth[p], static_cast<float>(max_depth_m));
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glDeleteRenderbuffers(4, rb);
  glDeleteFramebuffers(1, &fbo);
  return out;
}

}  // namespace glref
