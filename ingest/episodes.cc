#include "ingest/episodes.h"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "base/file.h"
#include "base/json.h"
#include "base/json_stream.h"
#include "base/log.h"

namespace agnav::ingest {
namespace {

const std::set<std::string> kEpisodeKeys = {"episode_id",     "trajectory_id",  "scene_id",
                                            "start_position", "start_rotation", "info",
                                            "goals",          "instruction",    "reference_path"};
const std::set<std::string> kTopKeys = {"episodes", "instruction_vocab"};

// Collects errors up to a limit, each prefixed with where it happened.
class Errors {
 public:
  Errors(std::string file, int max) : file_(std::move(file)), max_(max) {}
  void Add(const std::string& where, const std::string& what) {
    if (++count_ <= max_) lines_.push_back(file_ + ": " + where + ": " + what);
  }
  bool full() const { return count_ >= max_; }
  bool empty() const { return count_ == 0; }
  Status ToStatus() const {
    std::string msg;
    for (const auto& l : lines_) msg += (msg.empty() ? "" : "\n  ") + l;
    if (count_ > max_) msg += "\n  ... and " + std::to_string(count_ - max_) + " more errors";
    return Status::InvalidArgument(msg);
  }

 private:
  std::string file_;
  int max_;
  int count_ = 0;
  std::vector<std::string> lines_;
};

// A fixed-size vector (Vec3, a quaternion's std::array<double, 4>) of finite numbers.
template <typename V>
bool ReadVec(const Json& j, V* out) {
  const size_t n = out->size();
  if (!j.is_array() || j.size() != n) return false;
  for (size_t i = 0; i < n; ++i) {
    if (!j[i].is_number()) return false;
    (*out)[i] = j[i].get<double>();
    if (!std::isfinite((*out)[i])) return false;
  }
  return true;
}

// An id within int64 (a larger one, 2^63 say, is refused: it would wrap).
bool ReadId(const Json& j, int64_t* out) {
  if (j.is_number_unsigned()) {
    if (j.get<uint64_t>() > uint64_t(INT64_MAX)) return false;
    *out = static_cast<int64_t>(j.get<uint64_t>());
    return true;
  }
  if (j.is_number_integer()) {
    *out = j.get<int64_t>();
    return true;
  }
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    char* end = nullptr;
    errno = 0;
    long long v = std::strtoll(s.c_str(), &end, 10);
    if (!s.empty() && *end == '\0' && errno != ERANGE) {
      *out = v;
      return true;
    }
  }
  return false;
}

double Dist(const Vec3& a, const Vec3& b) { return (a - b).norm(); }

void ParseEpisode(const Json& j, const std::string& where, const EpisodeParseOptions& opt,
                  Errors* errors, std::set<std::string>* unknown_keys, store::Episode* e) {
  if (!j.is_object()) return errors->Add(where, "not an object");
  if (!j.contains("episode_id") || !ReadId(j["episode_id"], &e->episode_id)) {
    return errors->Add(where, "missing 'episode_id', or not an integer within int64");
  }
  std::string at = where + " (episode " + std::to_string(e->episode_id) + ")";
  if (j.contains("trajectory_id") && !ReadId(j["trajectory_id"], &e->trajectory_id)) {
    errors->Add(at, "'trajectory_id' is not an integer");
  }
  if (!j.contains("scene_id") || !j["scene_id"].is_string()) {
    errors->Add(at, "missing 'scene_id'");
  } else {
    e->scene_path = j["scene_id"].get<std::string>();
    auto id = SceneIdFromPath(e->scene_path);
    if (!id.ok())
      errors->Add(at, id.status().message());
    else
      e->scene_id = *id;
  }
  if (!j.contains("start_position") || !ReadVec(j["start_position"], &e->start_position)) {
    errors->Add(at, "'start_position' must be 3 finite numbers");
  }
  if (!j.contains("start_rotation") || !ReadVec(j["start_rotation"], &e->start_rotation)) {
    errors->Add(at, "'start_rotation' must be 4 finite numbers [x, y, z, w]");
  } else {
    const auto& q = e->start_rotation;
    double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (std::abs(norm - 1.0) > opt.quaternion_tolerance) {
      char buf[64];
      std::snprintf(buf, sizeof(buf), "%.6g", norm);
      errors->Add(at, std::string("'start_rotation' is not a unit quaternion (norm ") + buf + ")");
    }
  }
  if (!j.contains("goals") || !j["goals"].is_array() || j["goals"].empty()) {
    errors->Add(at, "'goals' must be a non-empty list");
  } else {
    for (size_t g = 0; g < j["goals"].size(); ++g) {
      const Json& gj = j["goals"][g];
      store::Goal goal;
      if (!gj.is_object() || !gj.contains("position") || !ReadVec(gj["position"], &goal.position)) {
        errors->Add(at, "goals[" + std::to_string(g) + "].position must be 3 finite numbers");
        continue;
      }
      if (gj.contains("radius")) {
        if (!gj["radius"].is_number() || !(gj["radius"].get<double>() > 0)) {
          errors->Add(at, "goals[" + std::to_string(g) + "].radius must be positive");
        } else {
          goal.radius = gj["radius"].get<double>();
        }
      }
      e->goals.push_back(goal);
    }
  }
  if (j.contains("info") && j["info"].is_object() && j["info"].contains("geodesic_distance")) {
    const Json& d = j["info"]["geodesic_distance"];
    if (d.is_number() && std::isfinite(d.get<double>())) {
      e->geodesic_distance = d.get<double>();
    } else {
      errors->Add(at, "info.geodesic_distance is not a finite number");
    }
  }
  if (!j.contains("instruction") || !j["instruction"].is_object() ||
      !j["instruction"].contains("instruction_text") ||
      !j["instruction"]["instruction_text"].is_string()) {
    errors->Add(at, "missing instruction.instruction_text");
  } else {
    const Json& ins = j["instruction"];
    e->instruction_text = ins["instruction_text"].get<std::string>();
    if (ins.contains("instruction_tokens")) {
      if (!ins["instruction_tokens"].is_array()) {
        errors->Add(at, "instruction.instruction_tokens is not a list");
      } else {
        for (const Json& t : ins["instruction_tokens"]) {
          if (!t.is_number_integer()) {
            errors->Add(at, "instruction.instruction_tokens holds a non-integer");
            break;
          }
          e->instruction_tokens.push_back(t.get<int64_t>());
        }
      }
    }
  }
  if (j.contains("reference_path")) {
    const Json& rp = j["reference_path"];
    bool ok = rp.is_array();
    for (size_t i = 0; ok && i < rp.size(); ++i) {
      Vec3 p = Vec3::Zero();
      ok = ReadVec(rp[i], &p);
      e->reference_path.push_back(p);
    }
    if (!ok) {
      errors->Add(at, "reference_path must be a list of 3-vectors");
    } else if (!e->reference_path.empty() && !e->goals.empty()) {
      double d0 = Dist(e->reference_path.front(), e->start_position);
      double d1 = Dist(e->reference_path.back(), e->goals.front().position);
      if (d0 > opt.endpoint_tolerance_m) {
        errors->Add(at, "reference_path[0] is " + std::to_string(d0) + " m from start_position");
      }
      if (d1 > opt.endpoint_tolerance_m) {
        errors->Add(at,
                    "reference_path[-1] is " + std::to_string(d1) + " m from goals[0].position");
      }
    }
  }
  // Unknown keys (top level and inside instruction/info) are kept verbatim.
  Json extra = Json::object();
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!kEpisodeKeys.count(it.key())) {
      extra[it.key()] = it.value();
      unknown_keys->insert(it.key());
    }
  }
  if (j.contains("instruction") && j["instruction"].is_object()) {
    for (auto it = j["instruction"].begin(); it != j["instruction"].end(); ++it) {
      if (it.key() != "instruction_text" && it.key() != "instruction_tokens") {
        extra["instruction"][it.key()] = it.value();
        unknown_keys->insert("instruction." + it.key());
      }
    }
  }
  if (j.contains("info") && j["info"].is_object()) {
    for (auto it = j["info"].begin(); it != j["info"].end(); ++it) {
      if (it.key() != "geodesic_distance") {
        extra["info"][it.key()] = it.value();
        unknown_keys->insert("info." + it.key());
      }
    }
  }
  e->extra_json = extra.dump();
}

void ApplyGt(const Json& g, const std::string& at, Errors* errors, store::Episode* e) {
  if (!g.is_object() || !g.contains("locations") || !g.contains("actions")) {
    return errors->Add(at, "gt entry must have 'locations' and 'actions'");
  }
  std::vector<Vec3> locs;
  if (!g["locations"].is_array()) return errors->Add(at, "gt locations is not a list");
  for (const Json& p : g["locations"]) {
    Vec3 v = Vec3::Zero();
    if (!ReadVec(p, &v)) return errors->Add(at, "gt locations must be 3-vectors");
    locs.push_back(v);
  }
  std::vector<int> actions;
  if (!g["actions"].is_array()) return errors->Add(at, "gt actions is not a list");
  for (const Json& a : g["actions"]) {
    if (!a.is_number_integer() || a.get<int>() < 0 || a.get<int>() > 3) {
      return errors->Add(at, "gt actions must be integers 0..3");
    }
    actions.push_back(a.get<int>());
  }
  int64_t forwards = std::count(actions.begin(), actions.end(), 1);
  if (g.contains("forward_steps")) {
    if (!g["forward_steps"].is_number_integer() || g["forward_steps"].get<int64_t>() != forwards) {
      return errors->Add(at, "gt forward_steps does not equal the number of MOVE_FORWARD actions");
    }
  }
  if (int64_t(locs.size()) != forwards + 1) {
    return errors->Add(at, "gt has " + std::to_string(locs.size()) + " locations for " +
                               std::to_string(forwards) + " forward steps (expected steps + 1)");
  }
  if (actions.empty() || actions.back() != 0 ||
      std::count(actions.begin(), actions.end(), 0) != 1) {
    return errors->Add(at, "gt actions must end with exactly one STOP (0)");
  }
  if (Dist(locs.front(), e->start_position) > 1e-3) {
    return errors->Add(at,
                       "gt locations[0] is not the episode's start_position "
                       "(gt file of another split?)");
  }
  e->has_gt = true;
  e->gt_locations = std::move(locs);
  e->gt_actions = std::move(actions);
}

}  // namespace

std::string SceneRelativePath(const std::string& scene_path) {
  static const std::string kPrefix = "data/scene_datasets/";
  if (scene_path.rfind(kPrefix, 0) == 0) return scene_path.substr(kPrefix.size());
  return scene_path;
}

Result<std::string> SceneIdFromPath(const std::string& scene_path) {
  std::string rel = SceneRelativePath(scene_path);
  if (rel.empty()) return Status::InvalidArgument("empty scene_id");
  for (unsigned char c : scene_path) {
    if (c < 0x20 || c == 0x7f) {
      return Status::InvalidArgument("scene_id '" + Excerpt(scene_path, 200) +
                                     "' holds a control character (shown as '?')");
    }
  }
  std::filesystem::path p(rel);
  if (p.is_absolute() || rel[0] == '/' || rel[0] == '\\') {
    return Status::InvalidArgument("scene_id '" + scene_path + "' is an absolute path");
  }
  for (const auto& part : p) {
    if (part == "..") {
      return Status::InvalidArgument("scene_id '" + scene_path +
                                     "' contains '..' and could escape the scenes root");
    }
  }
  std::string name = p.filename().string();
  std::string stem = name.substr(0, name.find('.'));
  if (stem.empty())
    return Status::InvalidArgument("scene_id '" + scene_path + "' has no file name");
  for (char c : stem) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) {
      return Status::InvalidArgument("scene_id '" + scene_path + "': scene name '" + stem +
                                     "' may only hold letters, digits, '_' and '-'");
    }
  }
  return stem;
}

namespace {

// The episodes file, streamed: each element of `episodes` is parsed and
// validated as it arrives, and only the Episode is kept.
class EpisodesVisitor : public JsonVisitor {
 public:
  EpisodesVisitor(const std::string& path, const std::string& split,
                  const EpisodeParseOptions& options, EpisodeFileReport* report)
      : path_(path),
        split_(split),
        options_(options),
        report_(report),
        errors_(path, options.max_errors) {}

  Action TopKey(const std::string& key) override {
    if (key == "episodes") {
      saw_episodes_ = true;
      return Action::kEachItem;
    }
    if (!kTopKeys.count(key)) {
      report_->warnings.push_back(path_ + ": unknown top-level key '" + key + "' ignored");
    }
    return Action::kSkip;
  }
  Status Value(const std::string&, Json) override { return Status::Ok(); }
  Status Item(const std::string&, const std::string& item, Json j) override {
    store::Episode e;
    e.split = split_;
    const std::string where = "/episodes/" + item;
    ParseEpisode(j, where, options_, &errors_, &unknown_keys_, &e);
    auto [it, inserted] = seen_.emplace(e.episode_id, item);
    if (!inserted && j.is_object() && j.contains("episode_id")) {
      errors_.Add(where, "duplicate episode_id " + std::to_string(e.episode_id) +
                             " (first at /episodes/" + it->second + ")");
    }
    episodes_.push_back(std::move(e));
    // Enough errors to show: stop reading.
    if (errors_.full()) return errors_.ToStatus();
    return Status::Ok();
  }

  Result<std::vector<store::Episode>> Finish() {
    if (!saw_episodes_) {
      return Status::InvalidArgument(path_ + ": expected an object with an 'episodes' list");
    }
    for (const std::string& k : unknown_keys_) {
      report_->warnings.push_back(path_ + ": unknown episode key '" + k +
                                  "' kept in the episode's extra fields");
    }
    if (!errors_.empty()) return errors_.ToStatus();
    return std::move(episodes_);
  }

 private:
  std::string path_, split_;
  EpisodeParseOptions options_;
  EpisodeFileReport* report_;
  Errors errors_;
  bool saw_episodes_ = false;
  std::set<std::string> unknown_keys_;
  std::vector<store::Episode> episodes_;
  std::map<int64_t, std::string> seen_;
};

// The gt file, streamed: a top-level object keyed by episode id, of which
// only the entries of our episodes are built.
class GtVisitor : public JsonVisitor {
 public:
  GtVisitor(const std::string& path, std::vector<store::Episode>* episodes,
            const EpisodeParseOptions& options)
      : errors_(path, options.max_errors) {
    for (store::Episode& e : *episodes) by_id_[std::to_string(e.episode_id)] = &e;
  }
  Action TopKey(const std::string& key) override {
    return by_id_.count(key) ? Action::kBuild : Action::kSkip;
  }
  Status Value(const std::string& key, Json g) override {
    store::Episode* e = by_id_[key];
    if (e->has_gt) {
      errors_.Add("/" + key, "a second ground-truth entry for episode " + key);
    } else {
      ApplyGt(g, "/" + key, &errors_, e);
    }
    if (errors_.full()) return errors_.ToStatus();
    return Status::Ok();
  }
  Status Item(const std::string&, const std::string&, Json) override { return Status::Ok(); }

  Status Finish(EpisodeFileReport* report) {
    for (const auto& [key, e] : by_id_) {
      if (!e->has_gt) {
        errors_.Add("episode " + key, "no ground-truth entry");
      } else {
        report->gt_matched++;
      }
    }
    return errors_.empty() ? Status::Ok() : errors_.ToStatus();
  }

 private:
  Errors errors_;
  std::map<std::string, store::Episode*> by_id_;
};

}  // namespace

Result<std::vector<store::Episode>> ParseEpisodeFiles(const std::string& episodes_path,
                                                      const std::string& gt_path,
                                                      const std::string& split,
                                                      const EpisodeParseOptions& options,
                                                      EpisodeFileReport* report) {
  JsonStreamOptions so;
  so.max_bytes = options.max_json_bytes;
  EpisodesVisitor visitor(episodes_path, split, options, report);
  RETURN_IF_ERROR(StreamJsonFile(episodes_path, &visitor, so));
  ASSIGN_OR_RETURN(std::vector<store::Episode> episodes, visitor.Finish());
  if (!gt_path.empty()) {
    GtVisitor gt(gt_path, &episodes, options);
    RETURN_IF_ERROR(StreamJsonFile(gt_path, &gt, so));
    RETURN_IF_ERROR(gt.Finish(report));
  }
  for (const auto& e : episodes) report->episodes_per_scene[e.scene_id]++;
  for (const auto& w : report->warnings) log::Warn("{}", w);
  return episodes;
}

}  // namespace agnav::ingest
