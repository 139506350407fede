#include "base/file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>

namespace agnav {
namespace {

std::string ErrnoText() { return std::strerror(errno); }

std::string TempName(const std::string& path) {
  static std::atomic<uint64_t> counter{0};
  return path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

}  // namespace

Result<std::string> ReadFile(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Status::IoError(path + ": cannot open: " + ErrnoText());
  struct stat st;
  if (::fstat(fd, &st) != 0) {
    Status s = Status::IoError(path + ": cannot stat: " + ErrnoText());
    ::close(fd);
    return s;
  }
  // Size the buffer once, then keep reading until EOF (the file may grow or
  // be a pipe, in which case st_size is only a hint).
  std::string out(static_cast<size_t>(std::max<off_t>(st.st_size, 0)) + 1, '\0');
  size_t done = 0;
  while (true) {
    if (done == out.size()) out.resize(out.size() * 2 + 4096);
    ssize_t n = ::read(fd, out.data() + done, out.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      Status s = Status::IoError(path + ": read error: " + ErrnoText());
      ::close(fd);
      return s;
    }
    if (n == 0) break;
    done += static_cast<size_t>(n);
  }
  ::close(fd);
  out.resize(done);
  return out;
}

namespace {

std::mutex g_faults_mu;
FileFaults g_faults;  // guarded by g_faults_mu

// Whether an armed fault fires now (counts it down).
bool Fault(int FileFaults::*counter) {
  std::lock_guard<std::mutex> lock(g_faults_mu);
  if (g_faults.*counter <= 0) return false;
  --(g_faults.*counter);
  return true;
}

ssize_t Write(int fd, const void* data, size_t n) {
  {
    std::lock_guard<std::mutex> lock(g_faults_mu);
    if (g_faults.writes_before_full == 0) {
      errno = ENOSPC;
      return -1;
    }
    if (g_faults.writes_before_full > 0) --g_faults.writes_before_full;
  }
  return ::write(fd, data, n);
}

int Fsync(int fd) {
  if (Fault(&FileFaults::fail_fsyncs)) {
    errno = EIO;
    return -1;
  }
  return ::fsync(fd);
}

int Rename(const char* from, const char* to) {
  if (Fault(&FileFaults::fail_renames)) {
    errno = EIO;
    return -1;
  }
  return ::rename(from, to);
}

// An errno as a Status, ENOSPC as "disk full".
Status ErrnoStatus(const std::string& what) {
  if (errno == ENOSPC || errno == EDQUOT) {
    return Status::IoError("disk full: free space and rerun to resume (" + what + ": " +
                           ErrnoText() + ")");
  }
  return Status::IoError(what + ": " + ErrnoText());
}

}  // namespace

void SetFileFaults(const FileFaults& faults) {
  std::lock_guard<std::mutex> lock(g_faults_mu);
  g_faults = faults;
}

Status SyncDirectory(const std::string& dir) {
  int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return ErrnoStatus(dir + ": cannot open the directory");
  const int rc = Fsync(fd);
  Status s = rc == 0 ? Status::Ok() : ErrnoStatus(dir + ": fsync of the directory failed");
  ::close(fd);
  return s;
}

Status RenameDurably(const std::string& from, const std::string& to) {
  if (Rename(from.c_str(), to.c_str()) != 0) return ErrnoStatus(to + ": rename failed");
  return SyncDirectory(std::filesystem::path(to).parent_path().string());
}

Status WriteFileAtomic(const std::string& path, std::span<const uint8_t> data) {
  std::string tmp = TempName(path);
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return ErrnoStatus(tmp + ": cannot create");
  // On any failure: the descriptor closed, the temp file gone, the old file as it was.
  auto fail = [&](const std::string& what) {
    Status s = ErrnoStatus(path + ": " + what);
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    return s;
  };
  size_t done = 0;
  while (done < data.size()) {
    ssize_t w = Write(fd, data.data() + done, data.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      return fail("write failed");
    }
    done += static_cast<size_t>(w);
  }
  if (Fsync(fd) != 0) return fail("fsync failed");
  const int closed = ::close(fd);
  fd = -1;
  if (closed != 0) return fail("close failed");
  if (Rename(tmp.c_str(), path.c_str()) != 0) return fail("rename failed");
  return SyncDirectory(std::filesystem::path(path).parent_path().string());
}

Status WriteFileAtomic(const std::string& path, const std::string& data) {
  return WriteFileAtomic(
      path, std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(data.data()), data.size()));
}

Result<std::string> ReadGzipFile(const std::string& path, bool allow_plain) {
  ASSIGN_OR_RETURN(std::string raw, ReadFile(path));
  bool is_gzip = raw.size() >= 2 && static_cast<uint8_t>(raw[0]) == 0x1f &&
                 static_cast<uint8_t>(raw[1]) == 0x8b;
  if (!is_gzip) {
    if (allow_plain) return raw;
    return Status::InvalidArgument(path + ": not a gzip file");
  }
  z_stream zs{};
  // 16 + MAX_WBITS: gzip wrapper only.
  if (inflateInit2(&zs, 16 + MAX_WBITS) != Z_OK) return Status::Internal("inflateInit2 failed");
  std::string out;
  out.reserve(raw.size() * 4);
  zs.next_in = reinterpret_cast<Bytef*>(raw.data());
  zs.avail_in = static_cast<uInt>(raw.size());
  char buf[1 << 16];
  int ret = Z_OK;
  while (true) {
    zs.next_out = reinterpret_cast<Bytef*>(buf);
    zs.avail_out = sizeof(buf);
    ret = inflate(&zs, Z_NO_FLUSH);
    out.append(buf, sizeof(buf) - zs.avail_out);
    if (ret == Z_STREAM_END) {
      // Concatenated gzip members are legal; continue if input remains.
      if (zs.avail_in == 0) break;
      inflateReset(&zs);
      continue;
    }
    if (ret != Z_OK) break;
    if (zs.avail_in == 0 && zs.avail_out != 0) {
      ret = Z_BUF_ERROR;  // input exhausted before the end of the stream
      break;
    }
  }
  std::string zmsg = zs.msg ? zs.msg : "";
  inflateEnd(&zs);
  if (ret != Z_STREAM_END) {
    if (ret == Z_BUF_ERROR) {
      return Status::Corruption(path + ": truncated gzip stream (unexpected end of file after " +
                                std::to_string(out.size()) + " decompressed bytes)");
    }
    return Status::Corruption(path + ": corrupt gzip stream" + (zmsg.empty() ? "" : ": " + zmsg));
  }
  return out;
}

Status WriteGzipFileAtomic(const std::string& path, const std::string& data, int level) {
  z_stream zs{};
  if (deflateInit2(&zs, level, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
    return Status::Internal("deflateInit2 failed");
  }
  gz_header header{};
  header.time = 0;  // deterministic output
  header.os = 3;    // unix
  deflateSetHeader(&zs, &header);
  std::string out;
  out.resize(deflateBound(&zs, data.size()) + 64);
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  zs.avail_in = static_cast<uInt>(data.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  int ret = deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  if (ret != Z_STREAM_END) return Status::Internal(path + ": gzip compression failed");
  return WriteFileAtomic(path, out);
}

Status MakeDirs(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) return Status::IoError(path + ": cannot create directory: " + ec.message());
  return Status::Ok();
}

bool FileExists(const std::string& path) {
  std::error_code ec;
  return std::filesystem::exists(path, ec);
}

Result<uint64_t> FileSize(const std::string& path) {
  std::error_code ec;
  auto size = std::filesystem::file_size(path, ec);
  if (ec) return Status::IoError(path + ": " + ec.message());
  return static_cast<uint64_t>(size);
}

}  // namespace agnav
