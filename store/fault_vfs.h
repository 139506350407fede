// A fault-injecting SQLite VFS (leveldb's fault-injecting Env, for the
// stores): it wraps the default VFS and fails, on request, the n-th write
// with SQLITE_FULL (a full disk), every sync with SQLITE_IOERR_FSYNC, or
// reports a damaged page (SQLITE_CORRUPT) on the n-th read of a file whose
// name matches. Installed as the default VFS, it serves every database the
// process opens afterwards; disarmed, it passes everything through.
//
// For tests. Thread safety: the counters are atomic; arm before the work.
#pragma once

#include <string>

namespace agnav::store {

struct StoreFaults {
  // Writes (xWrite) to files whose path contains `path_part` that succeed
  // before every later one fails with SQLITE_FULL; -1 = never.
  long writes_before_full = -1;
  bool fail_syncs = false;  // xSync fails with SQLITE_IOERR_FSYNC
  std::string path_part;    // "" = every file
};

// Installs the VFS as the default (once) and arms it with `faults`.
void SetStoreFaults(const StoreFaults& faults);
// Disarms it (the VFS stays installed, passing everything through).
void ClearStoreFaults();

}  // namespace agnav::store
