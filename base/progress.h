// Progress display for long loops (ingest, runs).
//
// On a TTY (stderr) it redraws one line: a bar, done/total, rate and ETA,
// then a caller's detail (e.g. "steps 514, 1.2M tokens, $3.41").
// Otherwise (Slurm logs, CI, pipes) it prints a plain line at most every
// `plain_interval_s` seconds plus one at the end, so logs stay readable.
//
// Thread safety: Add() may be called from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>

namespace agnav {

class Progress {
 public:
  struct Options {
    double plain_interval_s = 10.0;  // seconds between plain lines when not a TTY
    bool enabled = true;             // false: print nothing (e.g. --quiet)
    int force_tty = -1;              // -1 detect, 0 plain, 1 bar (tests)
    std::FILE* out = stderr;
  };

  Progress(std::string label, uint64_t total, Options options);
  Progress(std::string label, uint64_t total) : Progress(std::move(label), total, Options()) {}
  ~Progress();

  void Add(uint64_t n = 1);
  // Counts n as done without counting them in the rate (resumed work).
  void AddSkipped(uint64_t n = 1);
  // Text after the counts; redrawn at the next update (Add, or Refresh).
  void SetDetail(std::string detail);
  void Refresh() { Add(0); }
  void Finish();

  // "[=====>    ] 12/100 3.4/s elapsed 0:03 ETA 0:25 detail"; the rate
  // leaves out `skipped` of `done` (exposed for tests).
  static std::string FormatLine(const std::string& label, uint64_t done, uint64_t total,
                                double elapsed_s, bool bar, uint64_t skipped = 0,
                                const std::string& detail = "");

 private:
  void Draw(bool final_line);

  std::string label_;
  uint64_t total_;
  Options options_;
  bool tty_;
  std::atomic<uint64_t> done_{0}, skipped_{0};
  std::string detail_;  // guarded by mu_
  std::mutex mu_;
  std::chrono::steady_clock::time_point start_, last_draw_;
  bool finished_ = false;
};

}  // namespace agnav
