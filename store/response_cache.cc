#include "store/response_cache.h"

#include "base/clock.h"
#include "base/file.h"
#include "base/log.h"
#include "base/sha256.h"
#include "store/sqlite.h"

namespace agnav::store {
namespace {

const std::vector<Db::Migration>& CacheMigrations() {
  static const std::vector<Db::Migration> kMigrations = {
      {1, R"sql(
        CREATE TABLE responses (
          key TEXT PRIMARY KEY,        -- SHA-256 hex of envelope
          envelope TEXT NOT NULL,      -- canonical request JSON, images by hash
          response TEXT NOT NULL,      -- the assistant message, verbatim
          usage TEXT NOT NULL,         -- JSON
          latency_s REAL NOT NULL,
          attempts INTEGER NOT NULL,
          created_at TEXT NOT NULL,
          hits INTEGER NOT NULL DEFAULT 0);
        CREATE TABLE images (
          sha256 TEXT PRIMARY KEY,
          mime TEXT NOT NULL,
          bytes BLOB NOT NULL);
      )sql"},
  };
  return kMigrations;
}

}  // namespace

Json CacheVerifyReport::ToJson() const {
  return Json{{"ok", ok()}, {"problems", problems}, {"entries", entries}, {"images", images}};
}

Json CacheSalvageReport::ToJson() const {
  return Json{{"entries", entries},
              {"images", images},
              {"entries_lost", entries_lost},
              {"images_lost", images_lost}};
}

namespace {

// Reads every row of `table` by rowid, skipping the ones that cannot be read
// (a damaged page): a scan that fails goes on after the row it failed at.
// `row` gets the statement positioned on a row and returns whether it was
// consistent.
template <typename Row>
Status ScanRows(Db* db, const std::string& table, const std::string& columns, int64_t* lost,
                Row row) {
  // The last rowid, when the table's right edge can be read; else probe
  // on until a long run of rows cannot be read.
  int64_t max_rowid = INT64_MAX;
  {
    ASSIGN_OR_RETURN(Statement q, db->Prepare("SELECT MAX(rowid) FROM " + table));
    auto r = q.Step();
    if (r.ok() && *r) max_rowid = q.ColumnInt(0);
  }
  int64_t next = 1, failed_in_a_row = 0;
  while (next <= max_rowid && failed_in_a_row < 1000) {
    auto q = db->Prepare("SELECT rowid, " + columns + " FROM " + table +
                         " NOT INDEXED WHERE rowid >= ? ORDER BY rowid");
    if (!q.ok()) return q.status();
    q->Bind(1, next);
    bool failed = false;
    while (true) {
      auto r = q->Step();
      if (!r.ok()) {
        failed = true;
        break;
      }
      if (!*r) break;
      next = q->ColumnInt(0) + 1;
      failed_in_a_row = 0;
      if (!row(*q)) ++*lost;
    }
    if (!failed) break;
    if (max_rowid != INT64_MAX) ++*lost;  // the row the scan failed at; go on after it
    ++failed_in_a_row;
    ++next;
  }
  return Status::Ok();
}

Result<std::unique_ptr<Db>> OpenDamaged(const std::string& path) {
  if (!FileExists(path)) return Status::NotFound(path + ": no such cache file");
  Db::Options o;
  o.create = false;
  o.read_only = true;
  return Db::Open(path, o);
}

}  // namespace

Result<CacheVerifyReport> ResponseCache::Verify(const std::string& path) {
  ASSIGN_OR_RETURN(auto db, OpenDamaged(path));
  CacheVerifyReport r;
  auto problems = db->Check(/*full=*/true, 20);
  if (!problems.ok()) {
    r.problems.push_back(problems.status().message());
  } else {
    r.problems = *problems;
  }
  int64_t bad_entries = 0, bad_images = 0;
  Status s =
      ScanRows(db.get(), "responses", "key, envelope, response", &bad_entries, [&](Statement& q) {
        const bool good =
            q.ColumnText(1) == Sha256Hex(q.ColumnText(2)) && Json::accept(q.ColumnText(3));
        r.entries += good;
        return good;
      });
  if (!s.ok()) r.problems.push_back("responses: " + s.message());
  s = ScanRows(db.get(), "images", "sha256, bytes", &bad_images, [&](Statement& q) {
    const bool good = q.ColumnText(1) == Sha256Hex(q.ColumnBlob(2));
    r.images += good;
    return good;
  });
  if (!s.ok()) r.problems.push_back("images: " + s.message());
  if (bad_entries > 0) {
    r.problems.push_back(std::to_string(bad_entries) +
                         " responses unreadable or not matching their key");
  }
  if (bad_images > 0) {
    r.problems.push_back(std::to_string(bad_images) +
                         " images unreadable or not matching their hash");
  }
  return r;
}

Result<CacheSalvageReport> ResponseCache::Salvage(const std::string& damaged,
                                                  const std::string& out) {
  if (FileExists(out)) {
    return Status::AlreadyExists(out + ": exists; salvage writes a new cache file");
  }
  ASSIGN_OR_RETURN(auto from, OpenDamaged(damaged));
  ASSIGN_OR_RETURN(auto to, ResponseCache::Open(out, /*create=*/true));
  CacheSalvageReport r;
  std::lock_guard<std::mutex> lock(to->mu_);
  ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(to->db_.get()));
  Status inner;
  Status s =
      ScanRows(from.get(), "images", "sha256, mime, bytes", &r.images_lost, [&](Statement& q) {
        const std::string sha = q.ColumnText(1), bytes = q.ColumnBlob(3);
        if (sha != Sha256Hex(bytes)) return false;
        auto ins =
            to->db_->Prepare("INSERT OR IGNORE INTO images(sha256, mime, bytes) VALUES (?, ?, ?)");
        if (!ins.ok()) return (inner = ins.status()).ok();
        ins->Bind(1, sha).Bind(2, q.ColumnText(2));
        ins->BindBlob(3, bytes.data(), bytes.size());
        if (Status w = ins->Run(); !w.ok()) return (inner = w).ok();
        ++r.images;
        return true;
      });
  RETURN_IF_ERROR(inner);
  RETURN_IF_ERROR(s.WithContext(damaged));
  s = ScanRows(from.get(), "responses",
               "key, envelope, response, usage, latency_s, attempts, created_at, hits",
               &r.entries_lost, [&](Statement& q) {
                 const std::string key = q.ColumnText(1), envelope = q.ColumnText(2);
                 if (key != Sha256Hex(envelope) || !Json::accept(q.ColumnText(3))) return false;
                 auto ins = to->db_->Prepare(
                     "INSERT OR IGNORE INTO responses(key, envelope, response, usage, latency_s, "
                     "attempts, created_at, hits) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
                 if (!ins.ok()) return (inner = ins.status()).ok();
                 ins->Bind(1, key).Bind(2, envelope).Bind(3, q.ColumnText(3));
                 ins->Bind(4, Json::accept(q.ColumnText(4)) ? q.ColumnText(4) : "{}");
                 ins->Bind(5, q.ColumnDouble(5)).Bind(6, q.ColumnInt(6));
                 ins->Bind(7, q.ColumnText(7)).Bind(8, q.ColumnInt(8));
                 if (Status w = ins->Run(); !w.ok()) return (inner = w).ok();
                 ++r.entries;
                 return true;
               });
  RETURN_IF_ERROR(inner);
  RETURN_IF_ERROR(s.WithContext(damaged));
  RETURN_IF_ERROR(txn.Commit());
  return r;
}

Json CacheStats::ToJson() const {
  return Json{{"entries", entries},
              {"images", images},
              {"hits", hits},
              {"response_bytes", response_bytes},
              {"image_bytes", image_bytes}};
}

ResponseCache::ResponseCache(std::string path, std::unique_ptr<Db> db)
    : path_(std::move(path)), db_(std::move(db)) {}
ResponseCache::~ResponseCache() = default;

std::string ResponseCache::DamagedHint(const std::string& path) {
  return "; agnav stopped using it: `agnav cache verify " + path +
         "` lists the damage, `agnav cache salvage " + path +
         " NEW.sqlite` copies every readable answer into a new cache; then put NEW.sqlite in "
         "its place (or set cache.path) and rerun";
}

Result<std::unique_ptr<ResponseCache>> ResponseCache::Open(const std::string& path, bool create) {
  Db::Options o;
  o.create = create;
  o.check = true;  // a damaged cache is refused before a run writes into it
  o.damaged_hint = DamagedHint(path);
  ASSIGN_OR_RETURN(auto db, Db::Open(path, o));
  RETURN_IF_ERROR(db->Migrate(CacheMigrations(), "response_cache"));
  return std::unique_ptr<ResponseCache>(new ResponseCache(path, std::move(db)));
}

Result<std::optional<CachedResponse>> ResponseCache::Get(const std::string& key, bool peek) {
  std::lock_guard<std::mutex> lock(mu_);
  if (auto it = pending_.find(key); it != pending_.end()) {
    CachedResponse c = it->second;
    c.images.clear();
    return std::optional<CachedResponse>(std::move(c));
  }
  ASSIGN_OR_RETURN(Statement q, db_->Prepare("SELECT envelope, response, usage, latency_s, "
                                             "attempts, created_at, hits FROM responses WHERE "
                                             "key = ?"));
  q.Bind(1, key);
  ASSIGN_OR_RETURN(bool row, q.Step());
  if (!row) return std::optional<CachedResponse>();
  CachedResponse c;
  c.key = key;
  c.envelope = q.ColumnText(0);
  c.response = q.ColumnText(1);
  c.usage = Json::parse(q.ColumnText(2), nullptr, false);
  if (c.usage.is_discarded()) {
    return Status::Corruption(path_ + ": entry " + key + ": usage is not JSON");
  }
  c.latency_s = q.ColumnDouble(3);
  c.attempts = static_cast<int>(q.ColumnInt(4));
  c.created_at = q.ColumnText(5);
  c.hits = q.ColumnInt(6) + (peek ? 0 : 1);
  if (peek) return std::optional<CachedResponse>(std::move(c));
  // The hit count is bookkeeping: a busy shared cache must not fail the answer.
  auto hit = db_->Prepare("UPDATE responses SET hits = hits + 1 WHERE key = ?");
  if (hit.ok()) {
    hit->Bind(1, key);
    Status counted = hit->Run();
    if (counted.code() == Status::Code::kDataLoss) return counted;
    if (!counted.ok()) log::Debug("{}: hit not counted: {}", path_, counted.message());
  }
  return std::optional<CachedResponse>(std::move(c));
}

Status ResponseCache::Put(const CachedResponse& e) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!damaged_.ok()) return damaged_;  // nothing more is written to a damaged file
  (void)FlushLocked();
  Status s = PutLocked(e);
  if (s.code() == Status::Code::kDataLoss) damaged_ = s;
  if (s.ok() || s.code() == Status::Code::kDataLoss) return s;
  pending_[e.key] = e;
  log::Warn("{}: the answer {} could not be written ({}); it is kept in memory and written later",
            path_, e.key.substr(0, 12), s.message());
  return Status::Ok();
}

void ResponseCache::set_busy_timeout_ms(int ms) {
  std::lock_guard<std::mutex> lock(mu_);
  db_->SetBusyTimeout(ms);
}

Status ResponseCache::Flush() {
  std::lock_guard<std::mutex> lock(mu_);
  return FlushLocked();
}

size_t ResponseCache::pending() const {
  std::lock_guard<std::mutex> lock(mu_);
  return pending_.size();
}

Status ResponseCache::FlushLocked() {
  if (!damaged_.ok()) return damaged_;
  for (auto it = pending_.begin(); it != pending_.end();) {
    Status s = PutLocked(it->second);
    if (!s.ok()) {
      return Status::FromCode(s.code(),
                              std::to_string(pending_.size()) +
                                  " answers paid for are not yet written: " + s.message());
    }
    it = pending_.erase(it);
  }
  return Status::Ok();
}

Status ResponseCache::PutLocked(const CachedResponse& e) {
  ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_.get()));
  for (const CachedImage& image : e.images) {
    ASSIGN_OR_RETURN(Statement i, db_->Prepare("INSERT OR IGNORE INTO images(sha256, mime, bytes) "
                                               "VALUES (?, ?, ?)"));
    i.Bind(1, image.sha256).Bind(2, image.mime).BindBlob(3, image.bytes.data(), image.bytes.size());
    RETURN_IF_ERROR(i.Run());
  }
  ASSIGN_OR_RETURN(Statement q, db_->Prepare("INSERT OR REPLACE INTO responses(key, envelope, "
                                             "response, usage, latency_s, attempts, created_at, "
                                             "hits) VALUES (?, ?, ?, ?, ?, ?, ?, 0)"));
  q.Bind(1, e.key).Bind(2, e.envelope).Bind(3, e.response).Bind(4, e.usage.dump());
  q.Bind(5, e.latency_s).Bind(6, e.attempts).Bind(7, UtcNowIso8601());
  RETURN_IF_ERROR(q.Run());
  return txn.Commit();
}

Result<std::optional<std::string>> ResponseCache::GetImage(const std::string& sha) {
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement q, db_->Prepare("SELECT bytes FROM images WHERE sha256 = ?"));
  q.Bind(1, sha);
  ASSIGN_OR_RETURN(bool row, q.Step());
  if (!row) return std::optional<std::string>();
  return std::optional<std::string>(q.ColumnBlob(0));
}

Result<CacheStats> ResponseCache::Stats() {
  std::lock_guard<std::mutex> lock(mu_);
  CacheStats s;
  ASSIGN_OR_RETURN(Statement r, db_->Prepare("SELECT COUNT(*), COALESCE(SUM(hits), 0), "
                                             "COALESCE(SUM(LENGTH(response)), 0) FROM responses"));
  ASSIGN_OR_RETURN(bool row, r.Step());
  if (row) {
    s.entries = r.ColumnInt(0);
    s.hits = r.ColumnInt(1);
    s.response_bytes = r.ColumnInt(2);
  }
  ASSIGN_OR_RETURN(Statement i, db_->Prepare("SELECT COUNT(*), COALESCE(SUM(LENGTH(bytes)), 0) "
                                             "FROM images"));
  ASSIGN_OR_RETURN(row, i.Step());
  if (row) {
    s.images = i.ColumnInt(0);
    s.image_bytes = i.ColumnInt(1);
  }
  return s;
}

Result<int64_t> ResponseCache::MergeFrom(const std::string& other) {
  // Opened first on its own, so a file that is no cache (or of another
  // schema) is refused before anything is attached.
  {
    Db::Options o;
    o.create = false;
    o.read_only = true;
    ASSIGN_OR_RETURN(auto probe, Db::Open(other, o));
    ASSIGN_OR_RETURN(int version, probe->SchemaVersion("response_cache"));
    if (version != CacheMigrations().back().version) {
      return Status::Unsupported(other + ": response cache schema version " +
                                 std::to_string(version) + ", this agnav reads " +
                                 std::to_string(CacheMigrations().back().version));
    }
  }
  std::lock_guard<std::mutex> lock(mu_);
  ASSIGN_OR_RETURN(Statement attach, db_->Prepare("ATTACH DATABASE ? AS other"));
  attach.Bind(1, other);
  RETURN_IF_ERROR(attach.Run().WithContext(other));
  int64_t added = 0;
  Status status = [&]() -> Status {
    ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_.get()));
    RETURN_IF_ERROR(db_->ExecScript(
        "INSERT OR IGNORE INTO main.images SELECT sha256, mime, bytes FROM other.images;"));
    ASSIGN_OR_RETURN(Statement put,
                     db_->Prepare("INSERT OR IGNORE INTO main.responses SELECT key, envelope, "
                                  "response, usage, latency_s, attempts, created_at, hits FROM "
                                  "other.responses"));
    RETURN_IF_ERROR(put.Run());
    added = db_->Changes();
    return txn.Commit();
  }();
  ASSIGN_OR_RETURN(Statement detach, db_->Prepare("DETACH DATABASE other"));
  Status detached = detach.Run();
  RETURN_IF_ERROR(status.WithContext(other));
  RETURN_IF_ERROR(detached);
  return added;
}

}  // namespace agnav::store
