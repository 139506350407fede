// Configuration files (YAML or JSON) where an unknown key is an error.
//
// A config is loaded into a JSON tree (YAML is converted), overridden with
// `--set a.b=value` pairs, then read through ConfigReader, which remembers
// which keys were consumed: Finish() reports the first key nobody asked for,
// naming the key path and the file ("run.yaml: unknown key 'sim.widht'"), the
// way pbrt reports unused scene parameters.
//
// Thread safety: values; a ConfigReader is used by one thread.
#pragma once

#include <nlohmann/json.hpp>

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "base/status.h"

namespace agnav {

using Json = nlohmann::json;

// Bounds on a config, checked before it costs anything: a file larger than
// kMaxConfigBytes is refused unread, and YAML aliases (which yaml-cpp shares
// and a converter would expand: a 1 KB "billion laughs" file is gigabytes)
// count towards a budget of kMaxConfigNodes converted nodes, nested at most
// kMaxConfigDepth deep.
inline constexpr size_t kMaxConfigBytes = 1 << 20;
inline constexpr size_t kMaxConfigNodes = 100000;
inline constexpr int kMaxConfigDepth = 64;

// Which file set each leaf key path of a loaded config ("sim.views" ->
// "configs/views-12.yaml"; "--set" for overrides), so errors can name the
// layer a key came from.
using ConfigSources = std::map<std::string, std::string>;

// Loads a .yaml/.yml/.json file into a JSON tree; parse errors name the file
// and line. A config may inherit: a top-level `base: FILE` (or a list of
// files, applied in order) names configs, relative to this file's
// directory, that are loaded first and deep-merged under it (mappings merge
// key by key; lists and scalars of this file replace the base's). A cycle
// of bases is an error naming the files. `sources`, when given, receives
// the file of every leaf key.
Result<Json> LoadConfigFile(const std::string& path, ConfigSources* sources = nullptr);
// Parses YAML text (JSON is YAML) into a JSON tree; `origin` names it in errors.
Result<Json> ParseYaml(const std::string& text, const std::string& origin);
// `over` merged into `*base` as LoadConfigFile merges layers.
void MergeConfig(Json* base, const Json& over);
// Applies "a.b.c=value"; value is parsed as a YAML scalar/flow value.
Status ApplyOverride(Json* root, const std::string& assignment);

// The spelling of each value of an options enum, parsed once where the
// config is read; the run compares enums, never strings. The first entry is
// listed first in errors.
template <typename E>
struct EnumName {
  E value;
  const char* name;
};
// The spelling of `value` in `names` ("" when it has none).
template <typename E>
const char* NameOf(std::span<const EnumName<E>> names, E value) {
  for (const auto& n : names) {
    if (n.value == value) return n.name;
  }
  return "";
}
// The value spelled `text`; nullopt when none is.
template <typename E>
std::optional<E> ParseEnum(std::span<const EnumName<E>> names, const std::string& text) {
  for (const auto& n : names) {
    if (text == n.name) return n.value;
  }
  return std::nullopt;
}
// "a, b or c": the spellings, for error messages.
template <typename E>
std::string EnumChoices(std::span<const EnumName<E>> names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) {
    if (i > 0) s += i + 1 == names.size() ? " or " : ", ";
    s += names[i].name;
  }
  return s;
}

// Reads typed values out of one JSON object, tracking consumed keys.
class ConfigReader {
 public:
  // `origin` is the file name; `path` the dotted key path of `object` ("" =
  // root); `sources` (optional) names the file of each key, for errors.
  ConfigReader(const Json& object, std::string origin, std::string path = "",
               std::shared_ptr<const ConfigSources> sources = nullptr);

  // Each Get leaves *out untouched when the key is absent; a present key of
  // the wrong type is an error naming the key.
  Status Get(const std::string& key, double* out);
  Status Get(const std::string& key, int* out);
  Status Get(const std::string& key, int64_t* out);
  Status Get(const std::string& key, bool* out);
  Status Get(const std::string& key, std::string* out);
  Status Get(const std::string& key, std::vector<std::string>* out);
  Status Get(const std::string& key, std::vector<int64_t>* out);
  // A number that may be unset: absent leaves *out as it is, null unsets it
  // (so `--set policy.temperature=null` removes an inherited value).
  Status GetOptional(const std::string& key, std::optional<double>* out);
  // A string that must spell one of `names`: "run.yaml: harness.action must
  // be pixel or candidates, not 'pixl'".
  template <typename E>
  Status GetEnum(const std::string& key, std::span<const EnumName<E>> names, E* out) {
    std::string text;
    if (!Has(key)) return Status::Ok();
    RETURN_IF_ERROR(Get(key, &text));
    std::optional<E> value = ParseEnum(names, text);
    if (!value) return EnumError(key, EnumChoices(names), text);
    *out = *value;
    return Status::Ok();
  }
  // A nested object; absent -> reader over an empty object.
  Result<ConfigReader> Child(const std::string& key);
  bool Has(const std::string& key) const;

  // Error for the first key present in the object but never read.
  Status Finish() const;
  // An options struct's Validate() result, told in this reader's terms: "run.yaml:
  // sim.views must be ..." for a message "views must be ..." (OK stays OK).
  Status InContext(const Status& validation) const;

  const std::string& origin() const { return origin_; }
  std::string KeyPath(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }

 private:
  const Json* Find(const std::string& key);
  Status TypeError(const std::string& key, const char* expected) const;
  Status EnumError(const std::string& key, const std::string& choices,
                   const std::string& text) const;
  // The file that set `key` (a leaf or a mapping below this reader).
  std::string OriginOf(const std::string& key) const;

  Json object_;
  std::string origin_;
  std::string path_;
  std::shared_ptr<const ConfigSources> sources_;
  std::set<std::string> used_;
};

}  // namespace agnav
