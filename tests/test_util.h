// Helpers shared by the tests: scratch directories, shared data paths, and
// running the agnav binary as a user would.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "base/status.h"

namespace agnav::testing {

// A fresh directory under $TMPDIR, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// Absolute path of a file under shared/data.
std::string SharedData(const std::string& rel);
// Absolute path of a file of this repository (e.g. "configs/agenticnav.yaml").
std::string SourcePath(const std::string& rel);

struct RunResult {
  int exit_code = -1;
  std::string out;        // stdout
  std::string err;        // stderr
  double peak_rss_mb = 0;  // RunAgnavArgs only: the process's peak resident memory
  double seconds = 0;      // RunAgnavArgs only: wall time
};
// Runs the agnav binary with `args` (a shell-quoted string).
RunResult RunAgnav(const std::string& args);
// Runs it with `args` as they are (no shell), measuring its peak memory.
RunResult RunAgnavArgs(const std::vector<std::string>& args);
// Starts it in the background (output to /dev/null); returns its pid, to be
// killed or waited for by the caller.
int SpawnAgnav(const std::vector<std::string>& args);

// An independent 95% percentile bootstrap of the mean of `x`, to check
// agnav's against: 32-bit Mersenne Twister through the standard library's
// sampler (agnav uses neither), numpy's interpolation of the percentiles.
std::pair<double, double> IndependentBootstrap(const std::vector<double>& x, int resamples,
                                               unsigned seed);

}  // namespace agnav::testing

#define ASSERT_OK(expr)                                \
  do {                                                 \
    const auto& agnav_s_ = (expr);                     \
    ASSERT_TRUE(agnav_s_.ok()) << agnav_s_.ToString(); \
  } while (0)
#define ASSERT_OK_R(expr)                                       \
  do {                                                          \
    const auto& agnav_r_ = (expr);                              \
    ASSERT_TRUE(agnav_r_.ok()) << agnav_r_.status().ToString(); \
  } while (0)
