#include "tests/test_util.h"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <random>

#include "base/file.h"

namespace agnav::testing {

TempDir::TempDir() {
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern = std::string(tmp ? tmp : "/tmp") + "/agnav-test-XXXXXX";
  char* made = ::mkdtemp(pattern.data());
  if (made == nullptr) std::abort();
  path_ = made;
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string SharedData(const std::string& rel) {
  return std::filesystem::absolute(std::string(AGNAV_SHARED_DATA) + "/" + rel)
      .lexically_normal()
      .string();
}

std::string SourcePath(const std::string& rel) { return std::string(AGNAV_SOURCE_DIR) + "/" + rel; }

RunResult RunAgnav(const std::string& args) {
  TempDir dir;
  std::string cmd = std::string("'") + AGNAV_BINARY + "' " + args + " >" + dir.path() + "/out 2>" +
                    dir.path() + "/err";
  RunResult r;
  int status = std::system(cmd.c_str());
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = ReadFile(dir.path() + "/out").value();
  r.err = ReadFile(dir.path() + "/err").value();
  return r;
}

RunResult RunAgnavArgs(const std::vector<std::string>& args) {
  TempDir dir;
  const std::string out = dir.path() + "/out", err = dir.path() + "/err";
  const auto start = std::chrono::steady_clock::now();
  pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(AGNAV_BINARY));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr)) {
      ::_exit(126);
    }
    ::execv(AGNAV_BINARY, argv.data());
    ::_exit(127);
  }
  int status = 0;
  struct rusage usage {};
  RunResult r;
  if (::wait4(pid, &status, 0, &usage) == pid) {
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.peak_rss_mb = usage.ru_maxrss / 1024.0;
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.out = ReadFile(out).value();
  r.err = ReadFile(err).value();
  return r;
}

int SpawnAgnav(const std::vector<std::string>& args) {
  pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(AGNAV_BINARY));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    std::freopen("/dev/null", "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    ::execv(AGNAV_BINARY, argv.data());
    ::_exit(127);
  }
  return static_cast<int>(pid);
}

std::pair<double, double> IndependentBootstrap(const std::vector<double>& x, int resamples,
                                               unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<size_t> pick(0, x.size() - 1);
  std::vector<double> means;
  for (int r = 0; r < resamples; ++r) {
    double s = 0;
    for (size_t i = 0; i < x.size(); ++i) s += x[pick(rng)];
    means.push_back(s / x.size());
  }
  std::sort(means.begin(), means.end());
  auto q = [&](double p) {
    const double h = (means.size() - 1) * p;
    const size_t lo = static_cast<size_t>(h);
    return means[lo] + (h - lo) * (means[std::min(lo + 1, means.size() - 1)] - means[lo]);
  };
  return {q(0.025), q(0.975)};
}

}  // namespace agnav::testing
