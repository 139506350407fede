#include "ingest/mesh_precheck.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>
#include <vector>

#include "base/file.h"
#include "base/utf8.h"

namespace agnav::ingest {
namespace {

Status CheckGlb(const std::string& path, const std::string& b) {
  auto u32 = [&](size_t o) {
    uint32_t v;
    std::memcpy(&v, b.data() + o, 4);
    return v;
  };
  if (b.size() < 20 || std::memcmp(b.data(), "glTF", 4) != 0) {
    return Status::InvalidArgument(path + ": not a binary glTF file (bad magic)");
  }
  if (u32(4) != 2) {
    return Status::Unsupported(path + ": glTF binary version " + std::to_string(u32(4)) +
                               " (only 2 is supported)");
  }
  if (u32(8) != b.size()) {
    return Status::InvalidArgument(path + ": glb header says " + std::to_string(u32(8)) +
                                   " bytes but the file has " + std::to_string(b.size()) +
                                   " (truncated or corrupt)");
  }
  size_t pos = 12;
  while (pos + 8 <= b.size()) {
    uint64_t len = u32(pos);
    if (pos + 8 + len > b.size()) {
      return Status::InvalidArgument(path + ": glb chunk at byte " + std::to_string(pos) +
                                     " runs past the end of the file");
    }
    pos += 8 + len;
  }
  return Status::Ok();
}

int PlyTypeSize(const std::string& t) {
  static const std::map<std::string, int> kSizes = {
      {"char", 1},  {"uchar", 1},   {"int8", 1},   {"uint8", 1},  {"short", 2}, {"ushort", 2},
      {"int16", 2}, {"uint16", 2},  {"int", 4},    {"uint", 4},   {"int32", 4}, {"uint32", 4},
      {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
  auto it = kSizes.find(t);
  return it == kSizes.end() ? -1 : it->second;
}

struct PlyProperty {
  int size = 0;        // scalar size, or list item size
  int count_size = 0;  // > 0 for lists: size of the count
};
struct PlyElement {
  uint64_t count = 0;
  std::vector<PlyProperty> props;
};

uint64_t ReadCount(const char* p, int size, bool big_endian) {
  uint64_t v = 0;
  for (int i = 0; i < size; ++i) {
    uint8_t byte = static_cast<uint8_t>(p[big_endian ? i : size - 1 - i]);
    v = (v << 8) | byte;
  }
  return v;
}

Status CheckPly(const std::string& path, const std::string& b) {
  size_t end = b.find("end_header");
  if (b.compare(0, 3, "ply") != 0) return Status::InvalidArgument(path + ": not a PLY file");
  if (end == std::string::npos) {
    return Status::InvalidArgument(path + ": PLY header has no end_header (truncated file?)");
  }
  size_t payload = b.find('\n', end);
  if (payload == std::string::npos) return Status::InvalidArgument(path + ": PLY header truncated");
  payload += 1;
  std::istringstream header(b.substr(0, end));
  std::string line, format;
  std::vector<PlyElement> elements;
  while (std::getline(header, line)) {
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "format") {
      ls >> format;
    } else if (word == "element") {
      std::string name;
      PlyElement e;
      ls >> name >> e.count;
      if (!ls) return Status::InvalidArgument(path + ": bad PLY element line '" + line + "'");
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty())
        return Status::InvalidArgument(path + ": PLY property before any element");
      std::string type;
      ls >> type;
      PlyProperty prop;
      if (type == "list") {
        std::string count_type, item_type;
        ls >> count_type >> item_type;
        prop.count_size = PlyTypeSize(count_type);
        prop.size = PlyTypeSize(item_type);
        if (prop.count_size < 0) prop.size = -1;
      } else {
        prop.size = PlyTypeSize(type);
      }
      if (prop.size < 0)
        return Status::InvalidArgument(path + ": unknown PLY type in '" + line + "'");
      elements.back().props.push_back(prop);
    }
  }
  if (format == "ascii") {
    uint64_t declared = 0;
    for (const PlyElement& e : elements) declared += e.count;
    uint64_t lines = std::count(b.begin() + payload, b.end(), '\n') + (b.back() != '\n' ? 1 : 0);
    if (lines < declared) {
      return Status::InvalidArgument(path + ": PLY has " + std::to_string(lines) +
                                     " data lines, its "
                                     "header declares " +
                                     std::to_string(declared) + " (truncated file)");
    }
    return Status::Ok();
  }
  if (format != "binary_little_endian" && format != "binary_big_endian") {
    return Status::InvalidArgument(path + ": unknown PLY format '" + format + "'");
  }
  // Walk the payload exactly (list lengths included): Assimp must never read past the end.
  const bool big = format == "binary_big_endian";
  uint64_t pos = payload;
  const uint64_t size = b.size();
  for (const PlyElement& e : elements) {
    uint64_t fixed = 0;
    bool has_list = false;
    for (const PlyProperty& p : e.props) {
      if (p.count_size > 0)
        has_list = true;
      else
        fixed += p.size;
    }
    if (!has_list) {
      pos += e.count * fixed;
      if (pos > size) break;
      continue;
    }
    for (uint64_t i = 0; i < e.count && pos <= size; ++i) {
      for (const PlyProperty& p : e.props) {
        if (p.count_size == 0) {
          pos += p.size;
          continue;
        }
        if (pos + p.count_size > size) {
          pos = size + 1;
          break;
        }
        pos += p.count_size + ReadCount(b.data() + pos, p.count_size, big) * p.size;
      }
    }
  }
  if (pos > size) {
    return Status::InvalidArgument(path + ": PLY payload has " + std::to_string(size - payload) +
                                   " bytes, fewer than its header declares (truncated file)");
  }
  return Status::Ok();
}

}  // namespace

Status PrecheckMeshFile(const std::string& path) {
  std::string ext = AsciiLower(std::filesystem::path(path).extension().string());
  if (ext != ".glb" && ext != ".ply") return Status::Ok();
  ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  return ext == ".glb" ? CheckGlb(path, bytes) : CheckPly(path, bytes);
}

}  // namespace agnav::ingest
