// Wall-clock helpers: a stopwatch for per-stage timings and ISO-8601 UTC time.
#pragma once

#include <chrono>
#include <string>

namespace agnav {

class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double Seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void Reset() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

// "2026-12-15T00:06:37Z".
std::string UtcNowIso8601();
std::string UtcIso8601(std::chrono::system_clock::time_point t);

}  // namespace agnav
