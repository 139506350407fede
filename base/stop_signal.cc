#include "base/stop_signal.h"

#include <atomic>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <mutex>

#include <unistd.h>

namespace agnav {
namespace {

std::atomic<int> g_signal{0};
std::atomic<int> g_count{0};
std::atomic<int64_t> g_first_ns{0};  // CLOCK_MONOTONIC of the first signal (0: none)

int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);  // async-signal-safe
  return int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

void NoteFirst() {
  int64_t none = 0;
  g_first_ns.compare_exchange_strong(none, MonotonicNs());
}

void OnSignal(int signo) {
  g_count.fetch_add(1);
  NoteFirst();
  int expected = 0;
  if (!g_signal.compare_exchange_strong(expected, signo) && signo == SIGINT && expected == SIGINT) {
    _exit(128 + SIGINT);  // a second Ctrl-C: now
  }
  static const char kMsg[] = "agnav: stop signal received; finishing the current step\n";
  ssize_t ignored = write(STDERR_FILENO, kMsg, sizeof(kMsg) - 1);
  (void)ignored;
}

}  // namespace

void InstallStopSignalHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    struct sigaction sa;
    std::memset(&sa, 0, sizeof(sa));
    sa.sa_handler = OnSignal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    for (int s : {SIGTERM, SIGUSR1, SIGINT}) sigaction(s, &sa, nullptr);
  });
}

int StopSignal() { return g_signal.load(std::memory_order_relaxed); }
int StopSignalCount() { return g_count.load(std::memory_order_relaxed); }
double SecondsSinceStopSignal() {
  const int64_t first = g_first_ns.load();
  return first == 0 ? -1 : double(MonotonicNs() - first) / 1e9;
}
void RequestStop(int signo) {
  g_count.fetch_add(1);
  NoteFirst();
  int expected = 0;
  g_signal.compare_exchange_strong(expected, signo);
}
void ClearStopSignal() {
  g_signal.store(0);
  g_count.store(0);
  g_first_ns.store(0);
}

const char* StopSignalName(int signo) {
  switch (signo) {
    case SIGTERM:
      return "SIGTERM";
    case SIGUSR1:
      return "SIGUSR1";
    case SIGINT:
      return "SIGINT";
    default:
      return "a stop request";
  }
}

}  // namespace agnav
