// The response cache: an ordinary SQLite file (schema in docs/formats.md,
// "response cache") mapping a request key (SHA-256 of its canonical
// envelope, vlm/cached_policy.h) to the raw response, with its usage,
// latency and attempts; images are stored once by content hash, so the full
// request as sent can be shown again. A cache can be shared by runs and merged.
//
// Thread safety: internally locked; one ResponseCache may be shared by threads.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"

namespace agnav::store {

class Db;

struct CachedImage {
  std::string sha256;  // hex, of the bytes
  std::string mime;
  std::string bytes;
};

struct CachedResponse {
  std::string key;
  std::string envelope;  // canonical JSON the key hashes (images as {"sha256", "mime"})
  std::string response;  // raw response message JSON, verbatim
  Json usage = Json::object();
  double latency_s = 0;
  int attempts = 1;
  std::string created_at;
  int64_t hits = 0;
  // Images the envelope names, stored with the entry unless present (Put
  // only; Get leaves it empty).
  std::vector<CachedImage> images;
};

struct CacheStats {
  int64_t entries = 0, images = 0, hits = 0;
  int64_t response_bytes = 0, image_bytes = 0;
  Json ToJson() const;
};

// `agnav cache verify`: what SQLite's integrity check and a read of every
// entry find.
struct CacheVerifyReport {
  std::vector<std::string> problems;  // integrity_check's, then unreadable or mismatched rows
  int64_t entries = 0, images = 0;    // rows read back whole and consistent
  bool ok() const { return problems.empty(); }
  Json ToJson() const;
};

// `agnav cache salvage`: every entry and image that could be read whole
// and whose key is the SHA-256 of its content (envelope, image bytes),
// copied into a fresh cache.
struct CacheSalvageReport {
  int64_t entries = 0, images = 0;            // copied
  int64_t entries_lost = 0, images_lost = 0;  // unreadable or inconsistent
  Json ToJson() const;
};

class ResponseCache {
 public:
  // Checks the file (PRAGMA quick_check): a damaged one is DataLoss, with
  // what to do (DamagedHint); so is any later operation that meets damage,
  // after which nothing more is written to it.
  static Result<std::unique_ptr<ResponseCache>> Open(const std::string& path, bool create);
  static std::string DamagedHint(const std::string& path);
  // Integrity check plus a read of every row (read-only; works on a damaged file).
  static Result<CacheVerifyReport> Verify(const std::string& path);
  // Copies what can be read of `damaged` into a new cache file `out` (which
  // must not exist), row by row, so one damaged page costs only its rows.
  static Result<CacheSalvageReport> Salvage(const std::string& damaged, const std::string& out);
  ~ResponseCache();

  // The entry for `key`, counting a hit unless `peek`; nullopt on a miss.
  Result<std::optional<CachedResponse>> Get(const std::string& key, bool peek = false);
  // Stores (or, refreshing, replaces) an entry and its images in one
  // transaction: an entry is never stored without the images it names.
  // An answer is paid for by the time it is put, so a write that fails for
  // a reason that may pass (another writer holds a shared cache past the
  // busy timeout, an I/O error, a full disk) keeps the entry in memory:
  // Get answers from it, and every later Put and Flush tries the write
  // again. Only a damaged file (Corruption) is returned as an error.
  Status Put(const CachedResponse& entry);
  // Writes the entries kept in memory; an error (and they stay kept) when
  // some still cannot be written.
  Status Flush();
  size_t pending() const;
  Result<std::optional<std::string>> GetImage(const std::string& sha256);
  Result<CacheStats> Stats();
  // Adds the entries and images of the cache file `other` that this one
  // lacks (by key; an entry both hold is kept as it is here), in one
  // transaction: merging twice adds nothing the second time. Returns the
  // number of entries added.
  Result<int64_t> MergeFrom(const std::string& other);
  const std::string& path() const { return path_; }
  // How long a write waits for another writer of a shared cache (default 30 s).
  void set_busy_timeout_ms(int ms);

 private:
  ResponseCache(std::string path, std::unique_ptr<Db> db);
  Status PutLocked(const CachedResponse& entry);
  Status FlushLocked();
  std::string path_;
  mutable std::mutex mu_;
  std::map<std::string, CachedResponse> pending_;  // paid for, not yet written
  Status damaged_;                                 // DataLoss once met: no more writes
  std::unique_ptr<Db> db_;
};

}  // namespace agnav::store
