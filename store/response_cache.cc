#include "store/response_cache.h"

#include "base/clock.h"
#include "base/log.h"
#include "store/sqlite.h"

namespace agnav::store {
namespace {

const std::vector<Db::Migration>& Migrations() {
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

Result<std::unique_ptr<ResponseCache>> ResponseCache::Open(const std::string& path, bool create) {
  Db::Options o;
  o.create = create;
  ASSIGN_OR_RETURN(auto db, Db::Open(path, o));
  RETURN_IF_ERROR(db->Migrate(Migrations(), "response_cache"));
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
    if (counted.code() == Status::Code::kCorruption) return counted;
    if (!counted.ok()) log::Debug("{}: hit not counted: {}", path_, counted.message());
  }
  return std::optional<CachedResponse>(std::move(c));
}

Status ResponseCache::Put(const CachedResponse& e) {
  std::lock_guard<std::mutex> lock(mu_);
  (void)FlushLocked();
  Status s = PutLocked(e);
  if (s.ok() || s.code() == Status::Code::kCorruption) return s;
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
  for (auto it = pending_.begin(); it != pending_.end();) {
    Status s = PutLocked(it->second);
    if (!s.ok()) {
      return Status::FromCode(s.code(), std::to_string(pending_.size()) +
                                            " answers paid for are not yet written: " +
                                            s.message());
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
    if (version != Migrations().back().version) {
      return Status::Unsupported(other + ": response cache schema version " +
                                 std::to_string(version) + ", this agnav reads " +
                                 std::to_string(Migrations().back().version));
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
