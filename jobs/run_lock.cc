#include "jobs/run_lock.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <thread>

#include "base/clock.h"
#include "base/log.h"

namespace agnav::jobs {
namespace {

std::string HostName() {
  char buf[256] = {0};
  if (::gethostname(buf, sizeof(buf) - 1) != 0) return "unknown-host";
  return buf;
}

std::string ReadHolder(int fd) {
  char buf[512] = {0};
  const ssize_t n = ::pread(fd, buf, sizeof(buf) - 1, 0);
  std::string s = n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string();
  while (!s.empty() && (s.back() == '\n' || s.back() == '\0')) s.pop_back();
  return s;
}

// "host=H pid=P started=T".
void WriteHolder(int fd) {
  const std::string text = "host=" + HostName() + " pid=" + std::to_string(::getpid()) +
                           " started=" + UtcNowIso8601() + "\n";
  if (::ftruncate(fd, 0) == 0 && ::pwrite(fd, text.data(), text.size(), 0) > 0) ::fsync(fd);
}

// The pid in a holder line of this host, or 0.
pid_t HolderPidHere(const std::string& holder) {
  const std::string host = "host=" + HostName() + " ";
  if (holder.rfind(host, 0) != 0) return 0;
  const size_t at = holder.find("pid=");
  return at == std::string::npos ? 0 : static_cast<pid_t>(std::atoi(holder.c_str() + at + 4));
}

// AGNAV_RUN_LOCK_FD, when it names an open descriptor of `path`'s file.
int InheritedFd(const std::string& path) {
  const char* env = std::getenv("AGNAV_RUN_LOCK_FD");
  if (env == nullptr || *env == '\0') return -1;
  const int fd = std::atoi(env);
  struct stat a {
  }, b{};
  if (fd < 0 || ::fstat(fd, &a) != 0 || ::stat(path.c_str(), &b) != 0) return -1;
  if (a.st_dev != b.st_dev || a.st_ino != b.st_ino) return -1;
  return ::dup(fd);  // the same open file description: its flock is ours
}

}  // namespace

std::string RunLock::PathFor(const std::string& store_path, const std::string& lock_dir) {
  const std::filesystem::path p(store_path);
  const std::filesystem::path dir =
      lock_dir.empty() ? p.parent_path() : std::filesystem::path(lock_dir);
  return (dir / (p.filename().string() + ".lock")).string();
}

Result<RunLock> RunLock::Acquire(const std::string& store_path, const std::string& lock_dir,
                                 bool wait, const std::function<bool()>& cancelled) {
  const std::string path = PathFor(store_path, lock_dir);
  int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return Status::IoError(path + ": cannot open the run lock: " + std::strerror(errno));
  if (int inherited = InheritedFd(path); inherited >= 0) {
    ::close(fd);
    fd = inherited;
  }
  bool told = false;
  // `agnav status` may hold it shared for a moment (Holder): a few tries
  // before it counts as held.
  int tries = 0;
  while (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EWOULDBLOCK && ++tries < 10) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      continue;
    }
    if (errno != EWOULDBLOCK && errno != EINTR) {
      Status s = Status::IoError(path + ": cannot lock: " + std::strerror(errno));
      ::close(fd);
      return s;
    }
    const std::string holder = ReadHolder(fd);
    if (!wait) {
      ::close(fd);
      return Status::Unavailable(
          store_path + " is being written by another agnav (" +
          (holder.empty() ? "holder unknown" : holder) +
          "); two runs of one store would pay for the same requests twice. Wait for it to "
          "finish or stop it, or pass --wait to start when it ends");
    }
    if (!told) {
      log::Info("{}: waiting for the agnav that holds it ({})", store_path, holder);
      told = true;
    }
    if (cancelled && cancelled()) {
      ::close(fd);
      return Status::Cancelled(store_path + ": stopped while waiting for its lock");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  const std::string previous = ReadHolder(fd);
  if (const pid_t pid = HolderPidHere(previous);
      pid > 0 && pid != ::getpid() && ::kill(pid, 0) != 0 && errno == ESRCH) {
    log::Info("{}: taking over the lock of pid {}, which no longer runs", store_path, pid);
  }
  WriteHolder(fd);
  return RunLock(path, fd);
}

std::optional<std::string> RunLock::Holder(const std::string& store_path,
                                           const std::string& lock_dir) {
  const std::string path = PathFor(store_path, lock_dir);
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;  // never locked
  std::optional<std::string> holder;
  if (::flock(fd, LOCK_SH | LOCK_NB) == 0) {
    ::flock(fd, LOCK_UN);
  } else if (errno == EWOULDBLOCK) {
    holder = ReadHolder(fd);
  }
  ::close(fd);
  return holder;
}

RunLock::RunLock(RunLock&& o) noexcept : path_(std::move(o.path_)), fd_(o.fd_) { o.fd_ = -1; }

RunLock& RunLock::operator=(RunLock&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(o.path_);
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

RunLock::~RunLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases the flock
}

}  // namespace agnav::jobs
