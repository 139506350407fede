#include "base/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>

namespace agnav {
namespace {

std::string FormatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  long total = static_cast<long>(s + 0.5);
  char buf[32];
  if (total >= 3600) {
    std::snprintf(buf, sizeof(buf), "%ld:%02ld:%02ld", total / 3600, (total / 60) % 60, total % 60);
  } else {
    std::snprintf(buf, sizeof(buf), "%ld:%02ld", total / 60, total % 60);
  }
  return buf;
}

}  // namespace

Progress::Progress(std::string label, uint64_t total, Options options)
    : label_(std::move(label)), total_(total), options_(options) {
  tty_ = options_.force_tty >= 0 ? options_.force_tty == 1 : ::isatty(::fileno(options_.out)) == 1;
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

Progress::~Progress() { Finish(); }

std::string Progress::FormatLine(const std::string& label, uint64_t done, uint64_t total,
                                 double elapsed_s, bool bar, uint64_t skipped,
                                 const std::string& detail, const std::string& paused,
                                 double paused_s) {
  const uint64_t worked = done >= skipped ? done - skipped : 0;
  const double working_s = elapsed_s - std::min(elapsed_s, std::max(0.0, paused_s));
  double rate = working_s > 0 ? worked / working_s : 0.0;
  double eta = (rate > 0 && total >= done) ? (total - done) / rate : NAN;
  char buf[256];
  std::string out = label + " ";
  if (bar && total > 0) {
    const int kWidth = 24;
    int filled = static_cast<int>(kWidth * std::min<double>(1.0, double(done) / total));
    out += "[";
    for (int i = 0; i < kWidth; ++i) out += i < filled ? '=' : (i == filled ? '>' : ' ');
    out += "] ";
  }
  std::snprintf(buf, sizeof(buf), "%llu/%llu %.1f/s elapsed %s ",
                static_cast<unsigned long long>(done), static_cast<unsigned long long>(total), rate,
                FormatDuration(elapsed_s).c_str());
  out += buf;
  out += !paused.empty() && done < total
             ? paused
             : "ETA " + (done >= total ? std::string("0:00") : FormatDuration(eta));
  if (!detail.empty()) out += "  " + detail;
  return out;
}

void Progress::Add(uint64_t n) {
  done_ += n;
  if (!options_.enabled) return;
  auto now = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(mu_);
  double since = std::chrono::duration<double>(now - last_draw_).count();
  if ((tty_ && since >= 0.1) || (!tty_ && since >= options_.plain_interval_s)) {
    last_draw_ = now;
    Draw(false);
  }
}

void Progress::AddSkipped(uint64_t n) {
  skipped_ += n;
  Add(n);
}

void Progress::SetDetail(std::string detail) {
  std::lock_guard<std::mutex> lock(mu_);
  detail_ = std::move(detail);
}

void Progress::SetPaused(std::string why) {
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = std::chrono::steady_clock::now();
  if (!paused_.empty()) paused_s_ += std::chrono::duration<double>(now - paused_since_).count();
  paused_since_ = now;
  paused_ = std::move(why);
}

void Progress::Draw(bool final_line) {
  const auto now = std::chrono::steady_clock::now();
  double elapsed = std::chrono::duration<double>(now - start_).count();
  double paused_s = paused_s_;
  if (!paused_.empty()) paused_s += std::chrono::duration<double>(now - paused_since_).count();
  std::string line = FormatLine(label_, done_.load(), total_, elapsed, tty_, skipped_.load(),
                                detail_, paused_, paused_s);
  if (tty_) {
    std::fprintf(options_.out, "\r\033[K%s%s", line.c_str(), final_line ? "\n" : "");
  } else {
    std::fprintf(options_.out, "%s\n", line.c_str());
  }
  std::fflush(options_.out);
}

void Progress::Finish() {
  std::lock_guard<std::mutex> lock(mu_);
  if (finished_) return;
  finished_ = true;
  if (options_.enabled && total_ > 0) Draw(true);
}

}  // namespace agnav
