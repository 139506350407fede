// One writer per run store: an exclusive flock(2) on "<store>.lock" in the
// run directory, held while a process runs into the store. The file
// records who holds it (host, pid, start time), so a refusal can say.
//
// flock is released by the kernel when its holder dies, so the lock of a
// process killed with -9 is simply taken over (and the takeover logged).
// Over NFS, flock works only where the client emulates it with byte-range
// locks (Linux NFSv4 does); on filesystems that ignore it (some NFSv3
// mounts, some parallel filesystems) two runs on one store are not stopped:
// keep run directories on a filesystem with working locks, or never start a
// shard twice (README, "Runs at scale").
//
// A parent that took the lock (the sbatch template, for the whole task:
// copy in, run, copy back) passes it down in AGNAV_RUN_LOCK_FD; the child
// uses that descriptor when it is the same lock file.
//
// Thread safety: a RunLock is owned by one thread; it is movable, not copyable.
#pragma once

#include <functional>
#include <optional>
#include <string>

#include "base/status.h"

namespace agnav::jobs {

class RunLock {
 public:
  // The lock beside `store_path` (in `lock_dir`, "" = the store's own
  // directory). Unavailable naming the holder when another process holds
  // it; with `wait`, polls until it is free, or Cancelled when `cancelled`
  // says so.
  static Result<RunLock> Acquire(const std::string& store_path, const std::string& lock_dir,
                                 bool wait, const std::function<bool()>& cancelled = nullptr);
  // The lock file of a store.
  static std::string PathFor(const std::string& store_path, const std::string& lock_dir);
  // Whether a process holds the lock of `store_path` now (`agnav status`:
  // a store that says it waits is stale when none does): its holder line
  // ("host=H pid=P started=T"), or nullopt when none holds it. It tests
  // with a shared lock taken and let go at once, which an Acquire that
  // meets it waits out.
  static std::optional<std::string> Holder(const std::string& store_path,
                                           const std::string& lock_dir);

  RunLock(RunLock&& other) noexcept;
  RunLock& operator=(RunLock&& other) noexcept;
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;
  ~RunLock();

  const std::string& path() const { return path_; }

 private:
  RunLock(std::string path, int fd) : path_(std::move(path)), fd_(fd) {}
  std::string path_;
  int fd_ = -1;
};

}  // namespace agnav::jobs
