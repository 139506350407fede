// A directory that a command writes and owns (`agnav report --format html
// --out DIR`): it writes only into an empty directory, or one holding an
// earlier report of its own (marked by a manifest, ".agnav-report", listing
// the files it wrote). It never overwrites a file it did not write, and at
// the end it removes the files of the earlier report that this one did not
// write again (stale pages), and nothing else.
//
// Thread safety: one OutputDir per thread.
#pragma once

#include <set>
#include <string>

#include "base/status.h"

namespace agnav::review {

class OutputDir {
 public:
  static constexpr const char* kManifest = ".agnav-report";

  // Refuses a directory that holds files but no manifest, naming it.
  static Result<OutputDir> Open(const std::string& dir);

  // Writes `bytes` to DIR/`relative` (atomically; parent directories made).
  // Refuses a file that exists but is not in the earlier manifest.
  Status Write(const std::string& relative, const std::string& bytes);
  // Removes the stale files of the earlier report and writes the manifest.
  Status Finish();

  const std::string& dir() const { return dir_; }
  std::string PathOf(const std::string& relative) const { return dir_ + "/" + relative; }

 private:
  explicit OutputDir(std::string dir) : dir_(std::move(dir)) {}
  Status WriteManifest(const std::set<std::string>& files);
  std::string dir_;
  std::set<std::string> earlier_, written_;
};

}  // namespace agnav::review
