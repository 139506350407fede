#include "review/output_dir.h"

#include <filesystem>

#include "base/config.h"
#include "base/file.h"
#include "base/json.h"

namespace agnav::review {

namespace fs = std::filesystem;

Result<OutputDir> OutputDir::Open(const std::string& dir) {
  OutputDir out(dir);
  std::error_code ec;
  if (!fs::exists(dir, ec)) {
    RETURN_IF_ERROR(MakeDirs(dir));
    return out;
  }
  if (!fs::is_directory(dir, ec)) return Status::InvalidArgument(dir + ": not a directory");
  const std::string manifest = dir + "/" + kManifest;
  if (!FileExists(manifest)) {
    if (fs::directory_iterator(dir, ec) != fs::directory_iterator()) {
      return Status::InvalidArgument(
          dir + ": holds files but no earlier agnav report (no " + kManifest +
          "); the report writes only into an empty directory or over its own: choose another "
          "--out");
    }
    return out;
  }
  ASSIGN_OR_RETURN(std::string text, ReadFile(manifest));
  auto j = ParseJsonBounded(text, manifest);
  if (!j.ok() || !j->is_object() || !j->value("files", Json()).is_array()) {
    return Status::InvalidArgument(manifest + ": not an agnav report manifest; choose another "
                                   "--out (or remove the directory)");
  }
  for (const Json& f : (*j)["files"]) {
    if (!f.is_string()) continue;
    const std::string rel = f.get<std::string>();
    // Only plain relative paths inside the directory are ever ours.
    if (rel.empty() || rel[0] == '/' || rel.find("..") != std::string::npos) continue;
    out.earlier_.insert(rel);
  }
  return out;
}

Status OutputDir::Write(const std::string& relative, const std::string& bytes) {
  const std::string path = PathOf(relative);
  if (!written_.count(relative) && !earlier_.count(relative) && FileExists(path)) {
    return Status::AlreadyExists(path + ": exists and was not written by an earlier agnav "
                                 "report; it is left as it is (choose another --out)");
  }
  RETURN_IF_ERROR(MakeDirs(fs::path(path).parent_path().string()));
  written_.insert(relative);
  return WriteFileAtomic(path, bytes);
}

Status OutputDir::WriteManifest(const std::set<std::string>& files) {
  Json j = {{"agnav_report", 1}, {"files", Json(std::vector<std::string>(files.begin(), files.end()))}};
  return WriteFileAtomic(dir_ + "/" + kManifest, j.dump(1) + "\n");
}

Status OutputDir::Finish() {
  for (const std::string& rel : earlier_) {
    if (written_.count(rel)) continue;
    std::error_code ec;
    const fs::path p = PathOf(rel);
    fs::remove(p, ec);
    // And the directories that held only our files.
    for (fs::path d = p.parent_path(); d != fs::path(dir_) && fs::is_empty(d, ec) && !ec;
         d = d.parent_path()) {
      fs::remove(d, ec);
    }
  }
  return WriteManifest(written_);
}

}  // namespace agnav::review
