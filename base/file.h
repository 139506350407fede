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
Status WriteFileAtomic(const std::string& path, std::span<const uint8_t> data);
Status WriteFileAtomic(const std::string& path, const std::string& data);

// Reads a gzip file completely. A truncated or corrupt stream is an error
// naming the file ("unexpected end of file" for a truncated one). A file that
// is not gzip at all is read as plain bytes only if `allow_plain` is set.
Result<std::string> ReadGzipFile(const std::string& path, bool allow_plain = false);
// Gzip-compresses `data` into `path` atomically. The header's mtime is 0 (none),
// so output is byte-identical for identical input.
Status WriteGzipFileAtomic(const std::string& path, const std::string& data, int level = 6);

// Creates the directory and its parents; OK if it exists.
Status MakeDirs(const std::string& path);
bool FileExists(const std::string& path);
Result<uint64_t> FileSize(const std::string& path);

}  // namespace agnav
