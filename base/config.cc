#include "base/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>

#include "base/file.h"

namespace agnav {
namespace {

Result<Json> YamlToJson(const YAML::Node& node, const std::string& origin) {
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
      long long i = std::strtoll(s.c_str(), &end, 10);
      if (!s.empty() && end && *end == '\0') return Json(static_cast<int64_t>(i));
      double d = std::strtod(s.c_str(), &end);
      if (!s.empty() && end && *end == '\0' && std::isfinite(d)) return Json(d);
      return Json(s);
    }
    case YAML::NodeType::Sequence: {
      Json arr = Json::array();
      for (const auto& child : node) {
        ASSIGN_OR_RETURN(Json j, YamlToJson(child, origin));
        arr.push_back(std::move(j));
      }
      return arr;
    }
    case YAML::NodeType::Map: {
      Json obj = Json::object();
      for (const auto& kv : node) {
        std::string key = kv.first.as<std::string>();
        if (obj.contains(key)) {
          return Status::InvalidArgument(origin + ": line " +
                                         std::to_string(kv.first.Mark().line + 1) +
                                         ": duplicate key '" + key + "'");
        }
        ASSIGN_OR_RETURN(Json j, YamlToJson(kv.second, origin));
        obj[key] = std::move(j);
      }
      return obj;
    }
  }
  return Json(nullptr);
}

}  // namespace

Result<Json> ParseYaml(const std::string& text, const std::string& origin) {
  try {
    YAML::Node node = YAML::Load(text);
    return YamlToJson(node, origin);
  } catch (const YAML::Exception& e) {
    return Status::InvalidArgument(origin + ": line " + std::to_string(e.mark.line + 1) + ": " +
                                   e.msg);
  }
}

Result<Json> LoadConfigFile(const std::string& path) {
  ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return ParseYaml(text, path);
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

ConfigReader::ConfigReader(const Json& object, std::string origin, std::string path)
    : object_(object.is_null() ? Json::object() : object),
      origin_(std::move(origin)),
      path_(std::move(path)) {}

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
  return Status::InvalidArgument(origin_ + ": key '" + KeyPath(key) + "' must be " + expected);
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
  if (j == nullptr) return ConfigReader(Json::object(), origin_, KeyPath(key));
  if (!j->is_object()) return TypeError(key, "a mapping");
  return ConfigReader(*j, origin_, KeyPath(key));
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
      return Status::InvalidArgument(origin_ + ": unknown key '" + KeyPath(it.key()) + "'");
    }
  }
  return Status::Ok();
}

}  // namespace agnav
