#include "base/stop_signal.h"

#include <atomic>
#include <csignal>
#include <cstring>
#include <mutex>

#include <unistd.h>

namespace agnav {
namespace {

std::atomic<int> g_signal{0};
std::atomic<int> g_count{0};

void OnSignal(int signo) {
  g_count.fetch_add(1);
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
void RequestStop(int signo) {
  g_count.fetch_add(1);
  int expected = 0;
  g_signal.compare_exchange_strong(expected, signo);
}
void ClearStopSignal() {
  g_signal.store(0);
  g_count.store(0);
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
