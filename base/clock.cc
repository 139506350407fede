#include "base/clock.h"

#include <ctime>

namespace agnav {

std::string UtcNowIso8601() { return UtcIso8601(std::chrono::system_clock::now()); }

std::string UtcIso8601(std::chrono::system_clock::time_point when) {
  std::time_t t = std::chrono::system_clock::to_time_t(when);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace agnav
