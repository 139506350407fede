#include "ingest/glb_writer.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

namespace agnav::ingest {
namespace {

// glTF readers take keys in any order; ordered keeps the file as written.
using GltfJson = nlohmann::ordered_json;

constexpr int kFloat = 5126;
constexpr int kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;

class BinBuilder {
 public:
  // Appends bytes (4-byte aligned) and returns the bufferView index.
  int AddView(const void* data, size_t size, int target, GltfJson* views) {
    while (bin_.size() % 4) bin_.push_back(0);
    GltfJson v = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", size}};
    if (target) v["target"] = target;
    const uint8_t* p = static_cast<const uint8_t*>(data);
    bin_.insert(bin_.end(), p, p + size);
    views->push_back(v);
    return static_cast<int>(views->size() - 1);
  }
  std::vector<uint8_t>& bytes() { return bin_; }

 private:
  std::vector<uint8_t> bin_;
};

void PutU32(std::vector<uint8_t>* out, uint32_t v) {
  uint8_t b[4];
  std::memcpy(b, &v, 4);
  out->insert(out->end(), b, b + 4);
}

}  // namespace

std::vector<uint8_t> WriteGlb(const GlbScene& scene) {
  BinBuilder bin;
  GltfJson views = GltfJson::array(), accessors = GltfJson::array(), primitives = GltfJson::array();
  for (const GlbPrimitive& p : scene.primitives) {
    size_t nv = p.positions.size() / 3;
    std::array<float, 3> lo, hi;
    lo.fill(std::numeric_limits<float>::max());
    hi.fill(std::numeric_limits<float>::lowest());
    for (size_t i = 0; i < nv; ++i) {
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], p.positions[3 * i + k]);
        hi[k] = std::max(hi[k], p.positions[3 * i + k]);
      }
    }
    auto accessor = [&](int view, int type, size_t count, const char* kind) {
      accessors.push_back(
          {{"bufferView", view}, {"componentType", type}, {"count", count}, {"type", kind}});
      return static_cast<int>(accessors.size() - 1);
    };
    int pos =
        accessor(bin.AddView(p.positions.data(), p.positions.size() * 4, kArrayBuffer, &views),
                 kFloat, nv, "VEC3");
    accessors[pos]["min"] = lo;
    accessors[pos]["max"] = hi;
    GltfJson attributes = {{"POSITION", pos}};
    if (!p.normals.empty()) {
      attributes["NORMAL"] =
          accessor(bin.AddView(p.normals.data(), p.normals.size() * 4, kArrayBuffer, &views),
                   kFloat, nv, "VEC3");
    }
    if (!p.uvs.empty()) {
      attributes["TEXCOORD_0"] = accessor(
          bin.AddView(p.uvs.data(), p.uvs.size() * 4, kArrayBuffer, &views), kFloat, nv, "VEC2");
    }
    int idx =
        accessor(bin.AddView(p.indices.data(), p.indices.size() * 4, kElementArrayBuffer, &views),
                 kUnsignedInt, p.indices.size(), "SCALAR");
    primitives.push_back(
        {{"attributes", attributes}, {"indices", idx}, {"material", p.material}, {"mode", 4}});
  }
  GltfJson images = GltfJson::array(), textures = GltfJson::array(), samplers = GltfJson::array();
  for (size_t i = 0; i < scene.png_images.size(); ++i) {
    int view = bin.AddView(scene.png_images[i].data(), scene.png_images[i].size(), 0, &views);
    images.push_back({{"bufferView", view}, {"mimeType", "image/png"}});
  }
  // A glTF texture is an image and a sampler: one per distinct pair the materials use.
  auto texture_of = [&](const GlbMaterial& m) {
    GltfJson sampler = GltfJson::object();
    if (m.mag_filter != 0) sampler["magFilter"] = m.mag_filter;
    if (m.min_filter != 0) sampler["minFilter"] = m.min_filter;
    sampler["wrapS"] = m.wrap_s;
    sampler["wrapT"] = m.wrap_t;
    size_t si = std::find(samplers.begin(), samplers.end(), sampler) - samplers.begin();
    if (si == samplers.size()) samplers.push_back(sampler);
    GltfJson tex = {{"sampler", si}, {"source", m.texture}};
    size_t ti = std::find(textures.begin(), textures.end(), tex) - textures.begin();
    if (ti == textures.size()) textures.push_back(tex);
    return ti;
  };
  GltfJson materials = GltfJson::array();
  for (const GlbMaterial& m : scene.materials) {
    GltfJson pbr = {
        {"baseColorFactor", m.base_color}, {"metallicFactor", 0.0}, {"roughnessFactor", 1.0}};
    if (m.texture >= 0) pbr["baseColorTexture"] = {{"index", texture_of(m)}};
    materials.push_back({{"name", m.name}, {"pbrMetallicRoughness", pbr}});
  }
  GltfJson doc = {
      {"asset", {{"version", "2.0"}, {"generator", scene.generator}}},
      {"scene", 0},
      {"scenes", GltfJson::array({{{"nodes", {0}}}})},
      {"nodes", GltfJson::array({{{"name", "apartment"}, {"mesh", 0}}})},
      {"meshes", GltfJson::array({{{"name", "apartment"}, {"primitives", primitives}}})},
      {"materials", materials},
  };
  if (!scene.png_images.empty()) {
    doc["textures"] = textures;
    doc["images"] = images;
    doc["samplers"] = samplers;
  }
  doc["accessors"] = accessors;
  doc["bufferViews"] = views;
  std::vector<uint8_t>& b = bin.bytes();
  while (b.size() % 4) b.push_back(0);
  doc["buffers"] = GltfJson::array({{{"byteLength", b.size()}}});

  std::string json = doc.dump();
  while (json.size() % 4) json.push_back(' ');
  std::vector<uint8_t> out;
  out.reserve(12 + 8 + json.size() + 8 + b.size());
  PutU32(&out, 0x46546C67);  // "glTF"
  PutU32(&out, 2);
  PutU32(&out, static_cast<uint32_t>(12 + 8 + json.size() + 8 + b.size()));
  PutU32(&out, static_cast<uint32_t>(json.size()));
  PutU32(&out, 0x4E4F534A);  // "JSON"
  out.insert(out.end(), json.begin(), json.end());
  PutU32(&out, static_cast<uint32_t>(b.size()));
  PutU32(&out, 0x004E4942);  // "BIN\0"
  out.insert(out.end(), b.begin(), b.end());
  return out;
}

}  // namespace agnav::ingest
