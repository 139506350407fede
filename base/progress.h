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
  // While `why` is not empty the work is paused ("paused: provider
  // unavailable since T"): the line says so in place of an ETA, and the
  // time paused is left out of the rate. "" resumes.
  void SetPaused(std::string why);
  void Refresh() { Add(0); }
  void Finish();

  // "[=====>    ] 12/100 3.4/s elapsed 0:03 ETA 0:25 detail"; the rate
  // leaves out `skipped` of `done` and `paused_s` of the time, and `paused`
  // (when not empty) stands where the ETA would (exposed for tests).
  static std::string FormatLine(const std::string& label, uint64_t done, uint64_t total,
                                double elapsed_s, bool bar, uint64_t skipped = 0,
                                const std::string& detail = "", const std::string& paused = "",
                                double paused_s = 0);

 private:
  void Draw(bool final_line);

  std::string label_;
  uint64_t total_;
  Options options_;
  bool tty_;
  std::atomic<uint64_t> done_{0}, skipped_{0};
  std::string detail_;   // guarded by mu_
  std::string paused_;   // guarded by mu_
  double paused_s_ = 0;  // time paused before the pause now on (guarded by mu_)
  std::mutex mu_;
  std::chrono::steady_clock::time_point paused_since_;
  std::chrono::steady_clock::time_point start_, last_draw_;
  bool finished_ = false;
};

}  // namespace agnav
