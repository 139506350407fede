#include "base/config.h"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <filesystem>

#include "base/file.h"

namespace agnav {
namespace {

// Converts with a budget: aliases are shared nodes in yaml-cpp, so the
// budget counts each node every time it is reached.
struct Budget {
  size_t nodes = 0;
  const std::string& origin;
};

Result<Json> YamlToJson(const YAML::Node& node, Budget* budget, int depth) {
  const std::string& origin = budget->origin;
  if (++budget->nodes > kMaxConfigNodes) {
    return Status::InvalidArgument(origin + ": more than " + std::to_string(kMaxConfigNodes) +
                                   " values once its aliases are expanded; a config is far "
                                   "smaller (is it an alias bomb?)");
  }
  if (depth > kMaxConfigDepth) {
    return Status::InvalidArgument(origin + ": line " + std::to_string(node.Mark().line + 1) +
                                   ": nested more than " + std::to_string(kMaxConfigDepth) +
                                   " levels deep");
  }
  switch (node.Type()) {
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined:
      return Json(nullptr);
    case YAML::NodeType::Scalar: {
      const std::string& s = node.Scalar();
      if (node.Tag() == "!") return Json(s);  // quoted: always a string
      bool b;
      if (YAML::convert<bool>::decode(node, b) &&
          (s == "true" || s == "false" || s == "True" || s == "False")) {
        return Json(b);
      }
      if (s == "null" || s == "~") return Json(nullptr);
      char* end = nullptr;
      errno = 0;
      long long i = std::strtoll(s.c_str(), &end, 10);
      if (!s.empty() && end && *end == '\0') {
        if (errno == ERANGE) {
          return Status::InvalidArgument(origin + ": line " + std::to_string(node.Mark().line + 1) +
                                         ": integer " + s + " is outside the 64-bit range");
        }
        return Json(static_cast<int64_t>(i));
      }
      double d = std::strtod(s.c_str(), &end);
      if (!s.empty() && end && *end == '\0' && std::isfinite(d)) return Json(d);
      return Json(s);
    }
    case YAML::NodeType::Sequence: {
      Json arr = Json::array();
      for (const auto& child : node) {
        ASSIGN_OR_RETURN(Json j, YamlToJson(child, budget, depth + 1));
        arr.push_back(std::move(j));
      }
      return arr;
    }
    case YAML::NodeType::Map: {
      Json obj = Json::object();
      for (const auto& kv : node) {
        if (!kv.first.IsScalar()) {
          return Status::InvalidArgument(origin + ": line " +
                                         std::to_string(kv.first.Mark().line + 1) +
                                         ": a key must be a plain value");
        }
        std::string key = kv.first.Scalar();
        if (obj.contains(key)) {
          return Status::InvalidArgument(origin + ": line " +
                                         std::to_string(kv.first.Mark().line + 1) +
                                         ": duplicate key '" + key + "'");
        }
        ASSIGN_OR_RETURN(Json j, YamlToJson(kv.second, budget, depth + 1));
        obj[key] = std::move(j);
      }
      return obj;
    }
  }
  return Json(nullptr);
}

// Records the file of every leaf under `j` (key path `prefix`).
void RecordSources(const Json& j, const std::string& prefix, const std::string& file,
                   ConfigSources* out) {
  if (j.is_object() && !j.empty()) {
    for (const auto& [k, v] : j.items()) {
      RecordSources(v, prefix.empty() ? k : prefix + "." + k, file, out);
    }
    return;
  }
  (*out)[prefix] = file;
}

Result<Json> LoadLayers(const std::string& path, std::vector<std::string>* chain,
                        ConfigSources* sources) {
  std::error_code ec;
  std::string canonical = std::filesystem::weakly_canonical(path, ec).string();
  if (ec) canonical = path;
  for (const std::string& seen : *chain) {
    if (seen == canonical) {
      std::string cycle;
      for (const std::string& c : *chain) cycle += c + " -> ";
      return Status::InvalidArgument(path + ": its bases form a cycle (" + cycle + path + ")");
    }
  }
  if (chain->size() >= 16) {
    return Status::InvalidArgument(path + ": bases nest more than 16 deep");
  }
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxConfigBytes) {
    return Status::InvalidArgument(path + ": " + std::to_string(size) +
                                   " bytes; a config may hold at most " +
                                   std::to_string(kMaxConfigBytes) + " (1 MB)");
  }
  ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  if (text.size() > kMaxConfigBytes) {
    return Status::InvalidArgument(path + ": larger than 1 MB; a config is far smaller");
  }
  ASSIGN_OR_RETURN(Json layer, ParseYaml(text, path));
  if (!layer.is_object() || !layer.contains("base")) {
    if (sources != nullptr) RecordSources(layer, "", path, sources);
    return layer;
  }
  Json bases = layer["base"];
  layer.erase("base");
  if (bases.is_string()) bases = Json::array({bases});
  if (!bases.is_array() || bases.empty()) {
    return Status::InvalidArgument(path + ": key 'base' must be a file name or a list of them");
  }
  chain->push_back(canonical);
  Json merged = Json::object();
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  for (const Json& b : bases) {
    if (!b.is_string() || b.get<std::string>().empty()) {
      return Status::InvalidArgument(path + ": key 'base' must be a file name or a list of them");
    }
    const std::filesystem::path file = b.get<std::string>();
    const std::string base_path = file.is_absolute() ? file.string() : (dir / file).string();
    auto base = LoadLayers(base_path, chain, sources);
    if (!base.ok()) return base.status().WithContext(path + ": base " + b.get<std::string>());
    MergeConfig(&merged, *base);
  }
  chain->pop_back();
  if (sources != nullptr) RecordSources(layer, "", path, sources);
  MergeConfig(&merged, layer);
  return merged;
}

}  // namespace

void MergeConfig(Json* base, const Json& over) {
  if (!base->is_object() || !over.is_object()) {
    *base = over;
    return;
  }
  for (const auto& [k, v] : over.items()) {
    if (base->contains(k) && (*base)[k].is_object() && v.is_object()) {
      MergeConfig(&(*base)[k], v);
    } else {
      (*base)[k] = v;
    }
  }
}

Result<Json> ParseYaml(const std::string& text, const std::string& origin) {
  if (text.size() > kMaxConfigBytes) {
    return Status::InvalidArgument(origin + ": larger than 1 MB; a config is far smaller");
  }
  try {
    YAML::Node node = YAML::Load(text);
    Budget budget{0, origin};
    return YamlToJson(node, &budget, 0);
  } catch (const YAML::Exception& e) {
    return Status::InvalidArgument(origin + ": line " + std::to_string(e.mark.line + 1) + ": " +
                                   e.msg);
  } catch (const std::exception& e) {
    return Status::InvalidArgument(origin + ": " + e.what());
  }
}

Result<Json> LoadConfigFile(const std::string& path, ConfigSources* sources) {
  std::vector<std::string> chain;
  return LoadLayers(path, &chain, sources);
}

Status ApplyOverride(Json* root, const std::string& assignment) {
  size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    return Status::InvalidArgument("--set '" + assignment + "': expected key.path=value");
  }
  std::string path = assignment.substr(0, eq);
  ASSIGN_OR_RETURN(Json value, ParseYaml(assignment.substr(eq + 1), "--set " + path));
  Json* node = root;
  size_t start = 0;
  while (true) {
    size_t dot = path.find('.', start);
    std::string key =
        path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (key.empty()) return Status::InvalidArgument("--set '" + assignment + "': empty key");
    if (!node->is_object()) {
      if (!node->is_null()) {
        return Status::InvalidArgument("--set " + path + ": '" + key +
                                       "' is inside a non-object value");
      }
      *node = Json::object();
    }
    if (dot == std::string::npos) {
      (*node)[key] = std::move(value);
      return Status::Ok();
    }
    node = &(*node)[key];
    start = dot + 1;
  }
}

ConfigReader::ConfigReader(const Json& object, std::string origin, std::string path,
                           std::shared_ptr<const ConfigSources> sources)
    : object_(object.is_null() ? Json::object() : object),
      origin_(std::move(origin)),
      path_(std::move(path)),
      sources_(std::move(sources)) {}

std::string ConfigReader::OriginOf(const std::string& key) const {
  if (sources_ == nullptr) return origin_;
  const std::string full = KeyPath(key);
  auto it = sources_->lower_bound(full);  // the key itself, or the first leaf below it
  if (it != sources_->end() && (it->first == full || it->first.rfind(full + ".", 0) == 0)) {
    return it->second;
  }
  return origin_;
}

const Json* ConfigReader::Find(const std::string& key) {
  if (!object_.is_object()) return nullptr;
  auto it = object_.find(key);
  if (it == object_.end()) return nullptr;
  used_.insert(key);
  return &*it;
}

bool ConfigReader::Has(const std::string& key) const {
  return object_.is_object() && object_.contains(key);
}

Status ConfigReader::TypeError(const std::string& key, const char* expected) const {
  return Status::InvalidArgument(OriginOf(key) + ": key '" + KeyPath(key) + "' must be " +
                                 expected);
}

Status ConfigReader::EnumError(const std::string& key, const std::string& choices,
                               const std::string& text) const {
  return Status::InvalidArgument(OriginOf(key) + ": " + KeyPath(key) + " must be " + choices +
                                 ", not '" + text + "'");
}

Status ConfigReader::Get(const std::string& key, double* out) {
  const Json* j = Find(key);
  if (j == nullptr) return Status::Ok();
  if (!j->is_number()) return TypeError(key, "a number");
  *out = j->get<double>();
  return Status::Ok();
}

Status ConfigReader::Get(const std::string& key, int64_t* out) {
  const Json* j = Find(key);
  if (j == nullptr) return Status::Ok();
  if (!j->is_number_integer()) return TypeError(key, "an integer");
  *out = j->get<int64_t>();
  return Status::Ok();
}

Status ConfigReader::Get(const std::string& key, int* out) {
  int64_t v = *out;
  RETURN_IF_ERROR(Get(key, &v));
  if (v < INT32_MIN || v > INT32_MAX) return TypeError(key, "a 32-bit integer");
  *out = static_cast<int>(v);
  return Status::Ok();
}

Status ConfigReader::Get(const std::string& key, bool* out) {
  const Json* j = Find(key);
  if (j == nullptr) return Status::Ok();
  if (!j->is_boolean()) return TypeError(key, "true or false");
  *out = j->get<bool>();
  return Status::Ok();
}

Status ConfigReader::Get(const std::string& key, std::string* out) {
  const Json* j = Find(key);
  if (j == nullptr) return Status::Ok();
  if (!j->is_string()) return TypeError(key, "a string");
  *out = j->get<std::string>();
  return Status::Ok();
}

Status ConfigReader::Get(const std::string& key, std::vector<std::string>* out) {
  const Json* j = Find(key);
  if (j == nullptr) return Status::Ok();
  if (!j->is_array()) return TypeError(key, "a list of strings");
  std::vector<std::string> v;
  for (const auto& e : *j) {
    if (!e.is_string()) return TypeError(key, "a list of strings");
    v.push_back(e.get<std::string>());
  }
  *out = std::move(v);
  return Status::Ok();
}

Status ConfigReader::Get(const std::string& key, std::vector<int64_t>* out) {
  const Json* j = Find(key);
  if (j == nullptr) return Status::Ok();
  if (!j->is_array()) return TypeError(key, "a list of integers");
  std::vector<int64_t> v;
  for (const auto& e : *j) {
    if (!e.is_number_integer()) return TypeError(key, "a list of integers");
    v.push_back(e.get<int64_t>());
  }
  *out = std::move(v);
  return Status::Ok();
}

Status ConfigReader::GetOptional(const std::string& key, std::optional<double>* out) {
  const Json* j = Find(key);
  if (j == nullptr) return Status::Ok();
  if (j->is_null()) {
    out->reset();
    return Status::Ok();
  }
  if (!j->is_number()) return TypeError(key, "a number or null");
  *out = j->get<double>();
  return Status::Ok();
}

Result<ConfigReader> ConfigReader::Child(const std::string& key) {
  const Json* j = Find(key);
  if (j == nullptr) return ConfigReader(Json::object(), origin_, KeyPath(key), sources_);
  if (!j->is_object()) return TypeError(key, "a mapping");
  return ConfigReader(*j, origin_, KeyPath(key), sources_);
}

Status ConfigReader::InContext(const Status& v) const {
  if (v.ok()) return v;
  return Status::FromCode(v.code(),
                          origin_ + ": " + (path_.empty() ? "" : path_ + ".") + v.message());
}

Status ConfigReader::Finish() const {
  if (!object_.is_object()) return Status::Ok();
  for (auto it = object_.begin(); it != object_.end(); ++it) {
    if (!used_.count(it.key())) {
      return Status::InvalidArgument(OriginOf(it.key()) + ": unknown key '" + KeyPath(it.key()) +
                                     "'");
    }
  }
  return Status::Ok();
}

}  // namespace agnav
