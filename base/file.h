// Whole-file I/O with the guarantees agnav's on-disk formats rely on.
//
// WriteFileAtomic writes to "<path>.tmp-<pid>-<n>", fsyncs, then renames over
// <path>: a reader sees the old file or the new one, never a torn one, and a
// crash leaves at most a stray temp file (never the final name half-written).
// Errors name the file.
//
// Thread safety: all functions are safe to call concurrently on distinct paths.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "base/status.h"

namespace agnav {

Result<std::string> ReadFile(const std::string& path);
// WriteFileAtomic and RenameDurably fsync the file, rename it, then fsync
// the directory, so that once they return the new name survives a power
// cut. ENOSPC reads "disk full: free space and rerun to resume".
Status WriteFileAtomic(const std::string& path, std::span<const uint8_t> data);
Status WriteFileAtomic(const std::string& path, const std::string& data);

// Reads a gzip file completely. A truncated or corrupt stream is an error
// naming the file ("unexpected end of file" for a truncated one). A file that
// is not gzip at all is read as plain bytes only if `allow_plain` is set.
Result<std::string> ReadGzipFile(const std::string& path, bool allow_plain = false);
// Gzip-compresses `data` into `path` atomically. The header's mtime is 0 (none),
// so output is byte-identical for identical input.
Status WriteGzipFileAtomic(const std::string& path, const std::string& data, int level = 6);

// rename(2) of `from` over `to`, then an fsync of `to`'s directory.
Status RenameDurably(const std::string& from, const std::string& to);
// fsync of a directory (after a rename or an unlink in it).
Status SyncDirectory(const std::string& dir);

// Fault injection for tests (leveldb's fault-injecting Env): the next file
// operations of this module fail as armed, process-wide. Not for production.
struct FileFaults {
  int fail_fsyncs = 0;         // the next N fsyncs fail with EIO
  int fail_renames = 0;        // the next N renames fail with EIO
  int writes_before_full = -1;  // writes that succeed before the next fails with ENOSPC
};
void SetFileFaults(const FileFaults& faults);

// Creates the directory and its parents; OK if it exists.
Status MakeDirs(const std::string& path);
bool FileExists(const std::string& path);
Result<uint64_t> FileSize(const std::string& path);

}  // namespace agnav
