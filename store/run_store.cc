#include "store/run_store.h"

#include <algorithm>
#include <iterator>
#include <map>
#include <set>
#include <span>

#include "base/clock.h"
#include "base/json.h"
#include "base/redact.h"
#include "base/utf8.h"
#include "store/sqlite.h"

namespace agnav::store {
namespace {

const std::vector<Db::Migration>& RunStoreMigrations() {
  static const std::vector<Db::Migration> kMigrations = {
      {1, R"sql(
        CREATE TABLE run (key TEXT PRIMARY KEY, value TEXT NOT NULL);
        CREATE TABLE episodes (
          episode_id INTEGER PRIMARY KEY,
          scene_id TEXT NOT NULL,
          status TEXT NOT NULL,
          end_reason TEXT NOT NULL DEFAULT '',
          error TEXT NOT NULL DEFAULT '',
          attempts INTEGER NOT NULL DEFAULT 0,
          metrics TEXT,                 -- JSON object, habitat-lab names
          info TEXT NOT NULL);          -- JSON: start_distance_m, reference, instruction
        CREATE TABLE steps (
          episode_id INTEGER NOT NULL REFERENCES episodes(episode_id),
          step INTEGER NOT NULL,
          pose_before TEXT NOT NULL,
          pose_after TEXT NOT NULL,
          vlm_calls TEXT NOT NULL,
          tool_calls TEXT NOT NULL,
          path TEXT NOT NULL,
          actions INTEGER NOT NULL,
          PRIMARY KEY (episode_id, step));
      )sql"},
      // Failures are counted apart from starts: a crash restart is not a
      // failed attempt (jobs.max_attempts).
      {2, R"sql(
        ALTER TABLE episodes ADD COLUMN failures INTEGER NOT NULL DEFAULT 0;
        UPDATE episodes SET failures = 1 WHERE status = 'failed';
      )sql"},
      // policy.mode: batch. A batch is recorded before it is created (the
      // intent, with its requests' custom ids) and again once it has an id,
      // so a killed run polls it instead of paying for it twice.
      {3, R"sql(
        CREATE TABLE batches (
          seq INTEGER PRIMARY KEY,
          round INTEGER NOT NULL,
          part INTEGER NOT NULL,
          intent TEXT NOT NULL UNIQUE,
          batch_id TEXT NOT NULL DEFAULT '',
          state TEXT NOT NULL,
          custom_ids TEXT NOT NULL,
          request_counts TEXT NOT NULL DEFAULT '{}',
          output_file_id TEXT NOT NULL DEFAULT '',
          error_file_id TEXT NOT NULL DEFAULT '',
          created_at TEXT NOT NULL,
          wait_s REAL NOT NULL DEFAULT 0,
          consumed INTEGER NOT NULL DEFAULT 0);
      )sql"},
  };
  return kMigrations;
}

}  // namespace

int RunStoreVersion() { return RunStoreMigrations().back().version; }

namespace {
// The oldest schema a reader takes as it is: every version after it only
// adds tables, which such a store reads as empty.
constexpr int kOldestReadable = 2;
constexpr int kBatchesSince = 3;
}  // namespace

namespace {

// Inserts `steps` as steps of `episode_id` (inside the caller's transaction).
Status InsertSteps(Db* db, int64_t episode_id, std::span<const StepRecord> steps) {
  ASSIGN_OR_RETURN(Statement ins, db->Prepare("INSERT INTO steps(episode_id, step, pose_before, "
                                              "pose_after, vlm_calls, tool_calls, path, actions) "
                                              "VALUES (?, ?, ?, ?, ?, ?, ?, ?)"));
  for (const StepRecord& s : steps) {
    ins.Reset();
    ins.Bind(1, episode_id).Bind(2, s.step).Bind(3, DumpJson(s.pose_before));
    ins.Bind(4, DumpJson(s.pose_after)).Bind(5, DumpJson(s.vlm_calls));
    ins.Bind(6, DumpJson(s.tool_calls)).Bind(7, DumpJson(s.path)).Bind(8, s.actions);
    RETURN_IF_ERROR(ins.Run());
  }
  return Status::Ok();
}

Result<Json> ParseColumn(const std::string& text, const std::string& where) {
  try {
    return Json::parse(text);
  } catch (const Json::exception& e) {
    return Status::Corruption(where + ": " + e.what());
  }
}

}  // namespace

RunStore::RunStore(std::string path, std::unique_ptr<Db> db, int version)
    : path_(std::move(path)), version_(version), db_(std::move(db)) {}
RunStore::~RunStore() = default;

Result<std::unique_ptr<RunStore>> RunStore::Open(const std::string& path, bool create) {
  Db::Options o;
  o.create = create;
  o.check = true;  // a damaged store is refused before a run writes into it
  o.damaged_hint =
      "; agnav stopped using it: restore it from a copy, or `agnav run CONFIG "
      "--force-new` starts the run over (its response cache is kept: no answer "
      "is paid for twice)";
  ASSIGN_OR_RETURN(auto db, Db::Open(path, o));
  RETURN_IF_ERROR(db->Migrate(RunStoreMigrations(), "run_store"));
  return std::unique_ptr<RunStore>(new RunStore(path, std::move(db), RunStoreVersion()));
}

Result<std::unique_ptr<RunStore>> RunStore::OpenReadOnly(const std::string& path) {
  Db::Options o;
  o.create = false;
  o.read_only = true;
  ASSIGN_OR_RETURN(auto db, Db::Open(path, o));
  // The schema must be this build's: reading does not migrate.
  ASSIGN_OR_RETURN(Statement q,
                   db->Prepare("SELECT version FROM schema_version WHERE name = 'run_store'"));
  ASSIGN_OR_RETURN(bool row, q.Step());
  const int latest = RunStoreMigrations().back().version;
  const int version = row ? q.ColumnInt(0) : 0;
  if (version < kOldestReadable || version > latest) {
    return Status::Unsupported(
        path + ": run store schema version " +
        (row ? std::to_string(version) : std::string("none")) + ", this agnav reads " +
        std::to_string(kOldestReadable) + " to " + std::to_string(latest) +
        (row && version < latest ? " (run agnav run on it to upgrade)" : ""));
  }
  return std::unique_ptr<RunStore>(new RunStore(path, std::move(db), version));
}

namespace {

// Leaf key paths of a JSON object ("harness.rho_max_m") and their values.
void Flatten(const Json& j, const std::string& prefix, std::map<std::string, std::string>* out) {
  if (j.is_object() && !j.empty()) {
    for (const auto& [k, v] : j.items()) Flatten(v, prefix.empty() ? k : prefix + "." + k, out);
    return;
  }
  (*out)[prefix] = j.dump();
}

}  // namespace

std::string ConfigDiff(const Json& before, const Json& after) {
  std::map<std::string, std::string> a, b;
  Flatten(before, "", &a);
  Flatten(after, "", &b);
  std::set<std::string> keys;
  for (const auto& [k, _] : a) keys.insert(k);
  for (const auto& [k, _] : b) keys.insert(k);
  std::string out;
  int n = 0;
  for (const std::string& k : keys) {
    auto x = a.find(k), y = b.find(k);
    const std::string va = x == a.end() ? "(none)" : x->second;
    const std::string vb = y == b.end() ? "(none)" : y->second;
    if (va == vb) continue;
    if (++n > 8) {
      out += "; ...";
      break;
    }
    auto shorten = [](const std::string& v) { return v.size() > 40 ? v.substr(0, 37) + "..." : v; };
    out += (out.empty() ? "" : "; ") + k + ": " + shorten(va) + " -> " + shorten(vb);
  }
  return out;
}
std::string EpisodeSetDiff(const std::set<int64_t>& before, const std::set<int64_t>& after,
                           const char* added_name, const char* removed_name) {
  std::vector<int64_t> added, removed;
  std::set_difference(after.begin(), after.end(), before.begin(), before.end(),
                      std::back_inserter(added));
  std::set_difference(before.begin(), before.end(), after.begin(), after.end(),
                      std::back_inserter(removed));
  auto few = [](const std::vector<int64_t>& ids) {
    std::string s;
    for (size_t i = 0; i < ids.size() && i < 5; ++i) s += (i ? ", " : "") + std::to_string(ids[i]);
    return s + (ids.size() > 5 ? ", ..." : "");
  };
  return std::to_string(added.size()) + " " + added_name + ": " + few(added) + "; " +
         std::to_string(removed.size()) + " " + removed_name + ": " + few(removed);
}

Status RunStore::Initialise(const Json& config, const std::string& sha,
                            const std::vector<RunEpisode>& episodes) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q, db_->Prepare("SELECT value FROM run WHERE key = 'config_sha256'"));
  ASSIGN_OR_RETURN(bool row, q.Step());
  if (row) {
    if (q.ColumnText(0) != sha) {
      ASSIGN_OR_RETURN(Statement c, db_->Prepare("SELECT value FROM run WHERE key = 'config'"));
      ASSIGN_OR_RETURN(bool has, c.Step());
      const Json stored = has ? Json::parse(c.ColumnText(0), nullptr, false) : Json();
      return Status::InvalidArgument(path_ + ": holds a run of another config (" +
                                     ConfigDiff(stored, config) +
                                     "); use another run_dir, or --force-new to start over");
    }
    // The same episode ids, no more, no less.
    ASSIGN_OR_RETURN(Statement c, db_->Prepare("SELECT episode_id FROM episodes"));
    std::set<int64_t> stored, wanted;
    while (true) {
      ASSIGN_OR_RETURN(bool more, c.Step());
      if (!more) break;
      stored.insert(c.ColumnInt(0));
    }
    for (const RunEpisode& e : episodes) wanted.insert(e.episode_id);
    if (stored != wanted) {
      return Status::InvalidArgument(path_ + ": holds another episode set (" +
                                     EpisodeSetDiff(stored, wanted, "new", "gone") +
                                     "); use another run_dir, or --force-new to start over");
    }
    return Status::Ok();
  }
  ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_.get()));
  ASSIGN_OR_RETURN(Statement put, db_->Prepare("INSERT INTO run(key, value) VALUES (?, ?)"));
  const std::pair<std::string, std::string> kv[] = {{"config", config.dump()},
                                                    {"config_sha256", sha},
                                                    {"version", std::to_string(RunStoreVersion())},
                                                    {"created_at", UtcNowIso8601()}};
  for (const auto& [k, v] : kv) {
    put.Reset();
    put.Bind(1, k).Bind(2, v);
    RETURN_IF_ERROR(put.Run());
  }
  ASSIGN_OR_RETURN(Statement ins, db_->Prepare("INSERT INTO episodes(episode_id, scene_id, status, "
                                               "info) VALUES (?, ?, ?, ?)"));
  for (const RunEpisode& e : episodes) {
    ins.Reset();
    ins.Bind(1, e.episode_id).Bind(2, e.scene_id).Bind(3, kEpisodePending).Bind(4, e.info.dump());
    RETURN_IF_ERROR(ins.Run());
  }
  return txn.Commit();
}

Result<Json> RunStore::Config() {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q, db_->Prepare("SELECT value FROM run WHERE key = 'config'"));
  ASSIGN_OR_RETURN(bool row, q.Step());
  if (!row) return Status::NotFound(path_ + ": no run config stored");
  return ParseColumn(q.ColumnText(0), path_ + ": run config");
}

Result<bool> RunStore::HasResults() {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q, db_->Prepare("SELECT (SELECT COUNT(*) FROM steps) + (SELECT "
                                             "COUNT(*) FROM episodes WHERE status IN ('done', "
                                             "'failed'))"));
  ASSIGN_OR_RETURN(bool row, q.Step());
  return row && q.ColumnInt(0) > 0;
}

Result<std::vector<RunEpisode>> RunStore::Episodes() {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q,
                   db_->Prepare("SELECT episode_id, scene_id, status, end_reason, error, attempts, "
                                "metrics, info, failures FROM episodes ORDER BY episode_id"));
  std::vector<RunEpisode> out;
  while (true) {
    ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    RunEpisode e;
    e.episode_id = q.ColumnInt(0);
    e.scene_id = q.ColumnText(1);
    e.status = q.ColumnText(2);
    e.end_reason = q.ColumnText(3);
    e.error = q.ColumnText(4);
    e.attempts = static_cast<int>(q.ColumnInt(5));
    std::string where = path_ + ": episode " + std::to_string(e.episode_id);
    if (!q.IsNull(6)) {
      ASSIGN_OR_RETURN(e.metrics, ParseColumn(q.ColumnText(6), where + ": metrics"));
    }
    ASSIGN_OR_RETURN(e.info, ParseColumn(q.ColumnText(7), where + ": info"));
    e.failures = static_cast<int>(q.ColumnInt(8));
    out.push_back(std::move(e));
  }
  return out;
}

Status RunStore::BeginEpisode(int64_t id, const Json& info) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_.get()));
  ASSIGN_OR_RETURN(Statement del, db_->Prepare("DELETE FROM steps WHERE episode_id = ?"));
  del.Bind(1, id);
  RETURN_IF_ERROR(del.Run());
  ASSIGN_OR_RETURN(Statement up, db_->Prepare("UPDATE episodes SET status = ?, attempts = "
                                              "attempts + 1, metrics = NULL, end_reason = '', "
                                              "error = '', info = ? WHERE episode_id = ?"));
  up.Bind(1, kEpisodeRunning).Bind(2, info.dump()).Bind(3, id);
  RETURN_IF_ERROR(up.Run());
  if (db_->Changes() != 1) {
    return Status::NotFound(path_ + ": episode " + std::to_string(id) + " is not in this run");
  }
  return txn.Commit();
}

Status RunStore::CommitStep(const StepRecord& s) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_.get()));
  RETURN_IF_ERROR(InsertSteps(db_.get(), s.episode_id, {&s, 1}));
  return txn.Commit();
}

Status RunStore::FinishEpisode(const RunEpisode& e) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement up,
                   db_->Prepare("UPDATE episodes SET status = ?, end_reason = ?, error = ?, "
                                "metrics = ?, failures = failures + ? WHERE episode_id = ?"));
  // Errors quote servers: no key is ever stored (base/redact.h).
  up.Bind(1, e.status).Bind(2, e.end_reason).Bind(3, ValidUtf8(Redact(e.error)));
  if (e.metrics.is_null()) {
    up.BindNull(4);
  } else {
    up.Bind(4, e.metrics.dump());
  }
  up.Bind(5, e.status == kEpisodeFailed ? 1 : 0).Bind(6, e.episode_id);
  return up.Run();
}

Result<std::vector<StepRecord>> RunStore::LoadSteps(int64_t id) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q, db_->Prepare("SELECT step, pose_before, pose_after, vlm_calls, "
                                             "tool_calls, path, actions FROM steps WHERE "
                                             "episode_id = ? ORDER BY step"));
  q.Bind(1, id);
  std::vector<StepRecord> out;
  while (true) {
    ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    StepRecord s;
    s.episode_id = id;
    s.step = static_cast<int>(q.ColumnInt(0));
    std::string where =
        path_ + ": episode " + std::to_string(id) + " step " + std::to_string(s.step);
    ASSIGN_OR_RETURN(s.pose_before, ParseColumn(q.ColumnText(1), where));
    ASSIGN_OR_RETURN(s.pose_after, ParseColumn(q.ColumnText(2), where));
    ASSIGN_OR_RETURN(s.vlm_calls, ParseColumn(q.ColumnText(3), where));
    ASSIGN_OR_RETURN(s.tool_calls, ParseColumn(q.ColumnText(4), where));
    ASSIGN_OR_RETURN(s.path, ParseColumn(q.ColumnText(5), where));
    s.actions = static_cast<int>(q.ColumnInt(6));
    out.push_back(std::move(s));
  }
  return out;
}

Result<std::map<std::string, std::string>> RunStore::RunInfo() {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q, db_->Prepare("SELECT key, value FROM run"));
  std::map<std::string, std::string> out;
  while (true) {
    ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    out[q.ColumnText(0)] = q.ColumnText(1);
  }
  return out;
}

Status RunStore::SetRunInfo(const std::string& key, const std::string& value) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement put,
                   db_->Prepare("INSERT OR REPLACE INTO run(key, value) VALUES (?, ?)"));
  put.Bind(1, key).Bind(2, value);
  return put.Run();
}

Status RunStore::PutEpisode(const RunEpisode& e, const std::vector<StepRecord>& steps) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_.get()));
  ASSIGN_OR_RETURN(Statement del, db_->Prepare("DELETE FROM steps WHERE episode_id = ?"));
  del.Bind(1, e.episode_id);
  RETURN_IF_ERROR(del.Run());
  ASSIGN_OR_RETURN(Statement put,
                   db_->Prepare("INSERT OR REPLACE INTO episodes(episode_id, scene_id, status, "
                                "end_reason, error, attempts, metrics, info, failures) VALUES (?, "
                                "?, ?, ?, ?, ?, ?, ?, ?)"));
  put.Bind(1, e.episode_id).Bind(2, e.scene_id).Bind(3, e.status).Bind(4, e.end_reason);
  put.Bind(5, e.error).Bind(6, e.attempts);
  if (e.metrics.is_null()) {
    put.BindNull(7);
  } else {
    put.Bind(7, e.metrics.dump());
  }
  put.Bind(8, e.info.dump()).Bind(9, e.failures);
  RETURN_IF_ERROR(put.Run());
  RETURN_IF_ERROR(InsertSteps(db_.get(), e.episode_id, steps));
  return txn.Commit();
}

Result<RunStore::Usage> RunStore::StepUsage() {
  std::lock_guard<std::mutex> lock(mu_);
  Usage u;
  ASSIGN_OR_RETURN(Statement n, db_->Prepare("SELECT count(*) FROM steps"));
  ASSIGN_OR_RETURN(bool row, n.Step());
  if (row) u.steps = n.ColumnInt(0);
  // One row per policy call that carries usage (scripted policies carry none).
  ASSIGN_OR_RETURN(Statement q, db_->Prepare(R"sql(
      SELECT coalesce(json_extract(c.value, '$.cached'), 0) AS cached, count(*),
             sum(coalesce(json_extract(c.value, '$.usage.prompt_tokens'), 0)),
             sum(coalesce(json_extract(c.value, '$.usage.completion_tokens'), 0)),
             sum(coalesce(json_extract(c.value, '$.usage.cost_usd'), 0.0))
      FROM steps, json_each(steps.vlm_calls) AS c
      WHERE json_type(c.value, '$.usage.prompt_tokens') IS NOT NULL
      GROUP BY cached)sql"));
  while (true) {
    ASSIGN_OR_RETURN(bool more, q.Step());
    if (!more) break;
    if (q.ColumnInt(0) != 0) {
      u.cache_hits += q.ColumnInt(1);
      u.cached_cost_usd += q.ColumnDouble(4);
      continue;
    }
    u.requests += q.ColumnInt(1);
    u.prompt_tokens += q.ColumnInt(2);
    u.completion_tokens += q.ColumnInt(3);
    u.cost_usd += q.ColumnDouble(4);
  }
  return u;
}

Result<std::map<int64_t, double>> RunStore::EpisodeCosts() {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q, db_->Prepare(R"sql(
      SELECT steps.episode_id, sum(coalesce(json_extract(c.value, '$.usage.cost_usd'), 0.0))
      FROM steps, json_each(steps.vlm_calls) AS c
      WHERE coalesce(json_extract(c.value, '$.cached'), 0) = 0
        AND json_type(c.value, '$.usage.cost_usd') IS NOT NULL
      GROUP BY steps.episode_id)sql"));
  std::map<int64_t, double> out;
  while (true) {
    ASSIGN_OR_RETURN(bool more, q.Step());
    if (!more) break;
    out[q.ColumnInt(0)] = q.ColumnDouble(1);
  }
  return out;
}

Result<int64_t> RunStore::AddBatch(const BatchRecord& b) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement put,
                   db_->Prepare("INSERT INTO batches(round, part, intent, batch_id, state, "
                                "custom_ids, request_counts, output_file_id, error_file_id, "
                                "created_at, wait_s, consumed) VALUES (?, ?, ?, ?, ?, ?, ?, ?, "
                                "?, ?, ?, ?)"));
  put.Bind(1, b.round).Bind(2, b.part).Bind(3, b.intent).Bind(4, b.batch_id).Bind(5, b.state);
  put.Bind(6, Json(b.custom_ids).dump()).Bind(7, b.request_counts.dump());
  put.Bind(8, b.output_file_id).Bind(9, b.error_file_id).Bind(10, b.created_at);
  put.Bind(11, b.wait_s).Bind(12, b.consumed ? 1 : 0);
  RETURN_IF_ERROR(put.Run());
  ASSIGN_OR_RETURN(Statement q, db_->Prepare("SELECT last_insert_rowid()"));
  ASSIGN_OR_RETURN(bool row, q.Step());
  if (!row) return Status::Internal(path_ + ": no rowid after inserting a batch");
  return q.ColumnInt(0);
}

Status RunStore::UpdateBatch(const BatchRecord& b) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement up,
                   db_->Prepare("UPDATE batches SET batch_id = ?, state = ?, request_counts = ?, "
                                "output_file_id = ?, error_file_id = ?, wait_s = ?, consumed = ? "
                                "WHERE seq = ?"));
  up.Bind(1, b.batch_id).Bind(2, b.state).Bind(3, b.request_counts.dump());
  up.Bind(4, b.output_file_id).Bind(5, b.error_file_id).Bind(6, b.wait_s);
  up.Bind(7, b.consumed ? 1 : 0).Bind(8, b.seq);
  return up.Run();
}

Result<std::vector<BatchRecord>> RunStore::Batches() {
  if (version_ < kBatchesSince) return std::vector<BatchRecord>{};  // a run made before batches
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q,
                   db_->Prepare("SELECT seq, round, part, intent, batch_id, state, custom_ids, "
                                "request_counts, output_file_id, error_file_id, created_at, "
                                "wait_s, consumed FROM batches ORDER BY seq"));
  std::vector<BatchRecord> out;
  while (true) {
    ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    BatchRecord b;
    b.seq = q.ColumnInt(0);
    b.round = static_cast<int>(q.ColumnInt(1));
    b.part = static_cast<int>(q.ColumnInt(2));
    b.intent = q.ColumnText(3);
    b.batch_id = q.ColumnText(4);
    b.state = q.ColumnText(5);
    const std::string where = path_ + ": batch " + std::to_string(b.seq);
    ASSIGN_OR_RETURN(Json ids, ParseColumn(q.ColumnText(6), where));
    if (!ids.is_array()) return Status::Corruption(where + ": custom_ids is not a list");
    for (const Json& id : ids) {
      if (!id.is_string()) return Status::Corruption(where + ": a custom id is not a string");
      b.custom_ids.push_back(id.get<std::string>());
    }
    ASSIGN_OR_RETURN(b.request_counts, ParseColumn(q.ColumnText(7), where));
    b.output_file_id = q.ColumnText(8);
    b.error_file_id = q.ColumnText(9);
    b.created_at = q.ColumnText(10);
    b.wait_s = q.ColumnDouble(11);
    b.consumed = q.ColumnInt(12) != 0;
    out.push_back(std::move(b));
  }
  return out;
}

}  // namespace agnav::store
