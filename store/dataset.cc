#include "store/dataset.h"

#include <nlohmann/json.hpp>

#include "base/file.h"
#include "store/sqlite.h"

namespace agnav::store {
namespace {

using Json = nlohmann::json;

const std::vector<Db::Migration>& DatasetMigrations() {
  static const std::vector<Db::Migration> kMigrations = {
      {1, R"sql(
        CREATE TABLE scenes (
          scene_id TEXT PRIMARY KEY,
          pack_file TEXT NOT NULL,
          source_paths TEXT NOT NULL,      -- JSON array
          source_sha256 TEXT NOT NULL,
          options_key TEXT NOT NULL,
          vertices INTEGER NOT NULL, triangles INTEGER NOT NULL,
          textures INTEGER NOT NULL, materials INTEGER NOT NULL,
          degenerate_dropped INTEGER NOT NULL,
          bounds TEXT NOT NULL,            -- JSON [[min], [max]]
          source_bytes INTEGER NOT NULL, pack_bytes INTEGER NOT NULL,
          ingested_at TEXT NOT NULL);
        CREATE TABLE episodes (
          split TEXT NOT NULL,
          episode_id INTEGER NOT NULL,
          trajectory_id INTEGER NOT NULL,
          scene_id TEXT NOT NULL,
          scene_path TEXT NOT NULL,
          instruction_text TEXT NOT NULL,
          instruction_tokens TEXT NOT NULL, -- JSON array of ints
          start_position TEXT NOT NULL,     -- JSON [x, y, z]
          start_rotation TEXT NOT NULL,     -- JSON [x, y, z, w]
          goals TEXT NOT NULL,              -- JSON [{position, radius}]
          geodesic_distance REAL,
          reference_path TEXT NOT NULL,     -- JSON [[x, y, z], ...]
          has_gt INTEGER NOT NULL,
          gt_locations TEXT NOT NULL,
          gt_actions TEXT NOT NULL,
          extra TEXT NOT NULL,              -- JSON object of uninterpreted source keys
          PRIMARY KEY (split, episode_id));
        CREATE INDEX episodes_by_scene ON episodes(split, scene_id);
      )sql"},
      {2, R"sql(
        CREATE TABLE split_checks (
          split TEXT PRIMARY KEY,
          check_json TEXT NOT NULL);      -- ingest/geodesic_check.h, as JSON
      )sql"},
  };
  return kMigrations;
}

SceneRecord SceneFromRow(const Statement& q) {
  SceneRecord r;
  r.scene_id = q.ColumnText(0);
  r.pack_file = q.ColumnText(1);
  r.source_paths = Json::parse(q.ColumnText(2)).get<std::vector<std::string>>();
  r.source_sha256 = q.ColumnText(3);
  r.options_key = q.ColumnText(4);
  r.vertices = q.ColumnInt(5);
  r.triangles = q.ColumnInt(6);
  r.textures = q.ColumnInt(7);
  r.materials = q.ColumnInt(8);
  r.degenerate_dropped = q.ColumnInt(9);
  Json b = Json::parse(q.ColumnText(10));
  r.bounds_min = b.at(0).get<Vec3>();
  r.bounds_max = b.at(1).get<Vec3>();
  r.source_bytes = q.ColumnInt(11);
  r.pack_bytes = q.ColumnInt(12);
  r.ingested_at = q.ColumnText(13);
  return r;
}

constexpr const char* kSceneColumns =
    "scene_id, pack_file, source_paths, source_sha256, options_key, vertices, triangles, textures, "
    "materials, degenerate_dropped, bounds, source_bytes, pack_bytes, ingested_at";

}  // namespace

Dataset::Dataset(std::string dir, std::unique_ptr<Db> db)
    : dir_(std::move(dir)), db_(std::move(db)) {}
Dataset::~Dataset() = default;

Result<std::unique_ptr<Dataset>> Dataset::Open(const std::string& dir, bool create) {
  std::string path = dir + "/dataset.sqlite";
  if (!create && !FileExists(path)) {
    return Status::NotFound(dir +
                            ": not an agnav dataset (no dataset.sqlite); run 'agnav ingest' first");
  }
  if (create) {
    RETURN_IF_ERROR(MakeDirs(dir + "/scenes"));
  }
  Db::Options options;
  options.create = create;
  options.damaged_hint = "; ingest the dataset again (agnav ingest ...) into a fresh directory";
  ASSIGN_OR_RETURN(std::unique_ptr<Db> db, Db::Open(path, options));
  RETURN_IF_ERROR(db->Migrate(DatasetMigrations(), "dataset"));
  return std::unique_ptr<Dataset>(new Dataset(dir, std::move(db)));
}

Status Dataset::PutSplitCheck(const std::string& split, const std::string& check_json) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q, db_->Prepare("INSERT OR REPLACE INTO split_checks(split, "
                                             "check_json) VALUES (?, ?)"));
  q.Bind(1, split).Bind(2, check_json);
  return q.Run();
}

Result<std::optional<std::string>> Dataset::SplitCheck(const std::string& split) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q,
                   db_->Prepare("SELECT check_json FROM split_checks WHERE split = ?"));
  q.Bind(1, split);
  ASSIGN_OR_RETURN(bool row, q.Step());
  if (!row) return std::optional<std::string>();
  return std::optional<std::string>(q.ColumnText(0));
}

std::string Dataset::ScenesDir() const { return dir_ + "/scenes"; }
std::string Dataset::PackPath(const std::string& scene_id) const {
  return ScenesDir() + "/" + scene_id + ".agscene";
}

Status Dataset::UpsertScene(const SceneRecord& r) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q,
                   db_->Prepare(std::string("INSERT OR REPLACE INTO scenes(") + kSceneColumns +
                                ") VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?)"));
  q.Bind(1, r.scene_id).Bind(2, r.pack_file).Bind(3, Json(r.source_paths).dump());
  q.Bind(4, r.source_sha256).Bind(5, r.options_key);
  q.Bind(6, int64_t(r.vertices)).Bind(7, int64_t(r.triangles)).Bind(8, int64_t(r.textures));
  q.Bind(9, int64_t(r.materials)).Bind(10, int64_t(r.degenerate_dropped));
  q.Bind(11, Json::array({r.bounds_min, r.bounds_max}).dump());
  q.Bind(12, int64_t(r.source_bytes)).Bind(13, int64_t(r.pack_bytes)).Bind(14, r.ingested_at);
  return q.Run();
}

Result<std::optional<SceneRecord>> Dataset::FindScene(const std::string& scene_id) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q, db_->Prepare(std::string("SELECT ") + kSceneColumns +
                                             " FROM scenes WHERE scene_id = ?"));
  q.Bind(1, scene_id);
  ASSIGN_OR_RETURN(bool row, q.Step());
  if (!row) return std::optional<SceneRecord>();
  try {
    return std::optional<SceneRecord>(SceneFromRow(q));
  } catch (const Json::exception& e) {
    return Status::Corruption(db_->path() + ": scene " + scene_id + ": " + e.what());
  }
}

Result<std::vector<SceneRecord>> Dataset::ListScenes() {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q, db_->Prepare(std::string("SELECT ") + kSceneColumns +
                                             " FROM scenes ORDER BY scene_id"));
  std::vector<SceneRecord> out;
  while (true) {
    ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    try {
      out.push_back(SceneFromRow(q));
    } catch (const Json::exception& e) {
      return Status::Corruption(db_->path() + ": scenes: " + e.what());
    }
  }
  return out;
}

Result<ScenePack> Dataset::LoadScene(const std::string& scene_id) {
  ASSIGN_OR_RETURN(std::optional<SceneRecord> rec, FindScene(scene_id));
  if (!rec) {
    return Status::NotFound(dir_ + ": no scene '" + scene_id +
                            "' (ingest it with 'agnav ingest scene')");
  }
  auto pack = ReadPack(dir_ + "/" + rec->pack_file);
  if (!pack.ok()) return pack.status().WithContext("scene " + scene_id);
  return pack;
}

Status Dataset::ReplaceSplit(const std::string& split, const std::vector<Episode>& episodes) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_.get()));
  ASSIGN_OR_RETURN(Statement del, db_->Prepare("DELETE FROM episodes WHERE split = ?"));
  del.Bind(1, split);
  RETURN_IF_ERROR(del.Run());
  // The split's check was of the episodes it held.
  ASSIGN_OR_RETURN(Statement del_check, db_->Prepare("DELETE FROM split_checks WHERE split = ?"));
  del_check.Bind(1, split);
  RETURN_IF_ERROR(del_check.Run());
  ASSIGN_OR_RETURN(
      Statement ins,
      db_->Prepare("INSERT INTO episodes(split, episode_id, trajectory_id, scene_id, scene_path, "
                   "instruction_text, instruction_tokens, start_position, start_rotation, goals, "
                   "geodesic_distance, reference_path, has_gt, gt_locations, gt_actions, extra) "
                   "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)"));
  for (const Episode& e : episodes) {
    Json goals = Json::array();
    for (const Goal& g : e.goals) goals.push_back({{"position", g.position}, {"radius", g.radius}});
    ins.Reset();
    ins.Bind(1, split).Bind(2, e.episode_id).Bind(3, e.trajectory_id).Bind(4, e.scene_id);
    ins.Bind(5, e.scene_path)
        .Bind(6, e.instruction_text)
        .Bind(7, Json(e.instruction_tokens).dump());
    ins.Bind(8, Json(e.start_position).dump()).Bind(9, Json(e.start_rotation).dump());
    ins.Bind(10, goals.dump());
    if (e.geodesic_distance)
      ins.Bind(11, *e.geodesic_distance);
    else
      ins.BindNull(11);
    ins.Bind(12, Json(e.reference_path).dump()).Bind(13, e.has_gt ? 1 : 0);
    ins.Bind(14, Json(e.gt_locations).dump()).Bind(15, Json(e.gt_actions).dump());
    ins.Bind(16, e.extra_json);
    Status s = ins.Run();
    if (!s.ok()) return s.WithContext("episode " + std::to_string(e.episode_id));
  }
  return txn.Commit();
}

Result<std::vector<Episode>> Dataset::LoadEpisodes(const std::string& split) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(
      Statement q,
      db_->Prepare(
          "SELECT episode_id, trajectory_id, scene_id, scene_path, instruction_text, "
          "instruction_tokens, start_position, start_rotation, goals, geodesic_distance, "
          "reference_path, has_gt, gt_locations, gt_actions, extra FROM episodes WHERE split = ? "
          "ORDER BY episode_id"));
  q.Bind(1, split);
  std::vector<Episode> out;
  while (true) {
    ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    Episode e;
    e.split = split;
    e.episode_id = q.ColumnInt(0);
    e.trajectory_id = q.ColumnInt(1);
    e.scene_id = q.ColumnText(2);
    e.scene_path = q.ColumnText(3);
    e.instruction_text = q.ColumnText(4);
    try {
      e.instruction_tokens = Json::parse(q.ColumnText(5)).get<std::vector<int64_t>>();
      e.start_position = Json::parse(q.ColumnText(6)).get<Vec3>();
      e.start_rotation = Json::parse(q.ColumnText(7)).get<std::array<double, 4>>();
      for (const auto& g : Json::parse(q.ColumnText(8))) {
        e.goals.push_back({g.at("position").get<Vec3>(), g.at("radius").get<double>()});
      }
      if (!q.IsNull(9)) e.geodesic_distance = q.ColumnDouble(9);
      e.reference_path = Json::parse(q.ColumnText(10)).get<std::vector<Vec3>>();
      e.has_gt = q.ColumnInt(11) != 0;
      e.gt_locations = Json::parse(q.ColumnText(12)).get<std::vector<Vec3>>();
      e.gt_actions = Json::parse(q.ColumnText(13)).get<std::vector<int>>();
    } catch (const Json::exception& ex) {
      return Status::Corruption(db_->path() + ": split " + split + " episode " +
                                std::to_string(e.episode_id) + ": " + ex.what());
    }
    e.extra_json = q.ColumnText(14);
    out.push_back(std::move(e));
  }
  return out;
}

Result<std::vector<std::string>> Dataset::ListSplits() {
  ASSIGN_OR_RETURN(auto counts, CountEpisodes());
  std::vector<std::string> out;
  for (const auto& [split, n] : counts) out.push_back(split);
  return out;
}

Result<std::map<std::string, int64_t>> Dataset::CountEpisodes() {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(
      Statement q,
      db_->Prepare("SELECT split, COUNT(*) FROM episodes GROUP BY split ORDER BY split"));
  std::map<std::string, int64_t> out;
  while (true) {
    ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    out[q.ColumnText(0)] = q.ColumnInt(1);
  }
  return out;
}

}  // namespace agnav::store
