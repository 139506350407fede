// Logging: spdlog to stderr with levels. stdout is reserved for --json output.
//
// Usage: agnav::log::Info("ingested {} ({} triangles)", id, n);
// Never log secrets (API keys): callers pass names of environment variables,
// not their values; every line also passes through Redact (base/redact.h),
// so a key a server echoed cannot reach the log.
//
// Thread safety: safe from any thread.
#pragma once

#include <spdlog/spdlog.h>

#include <string>

#include "base/redact.h"
#include "base/status.h"

namespace agnav::log {

enum class Level { kTrace, kDebug, kInfo, kWarn, kError, kOff };

// Installs the stderr logger. Call once from main; later calls change the level.
void Init(Level level);
// Parses "trace|debug|info|warn|error|off".
Result<Level> ParseLevel(const std::string& name);

namespace internal {
template <typename... Args>
void Log(spdlog::level::level_enum level, spdlog::format_string_t<Args...> fmt, Args&&... args) {
  if (!spdlog::should_log(level)) return;
  spdlog::log(level, "{}", Redact(fmt::format(fmt, std::forward<Args>(args)...)));
}
}  // namespace internal

template <typename... Args>
void Debug(spdlog::format_string_t<Args...> fmt, Args&&... args) {
  internal::Log(spdlog::level::debug, fmt, std::forward<Args>(args)...);
}
template <typename... Args>
void Info(spdlog::format_string_t<Args...> fmt, Args&&... args) {
  internal::Log(spdlog::level::info, fmt, std::forward<Args>(args)...);
}
template <typename... Args>
void Warn(spdlog::format_string_t<Args...> fmt, Args&&... args) {
  internal::Log(spdlog::level::warn, fmt, std::forward<Args>(args)...);
}
template <typename... Args>
void Error(spdlog::format_string_t<Args...> fmt, Args&&... args) {
  internal::Log(spdlog::level::err, fmt, std::forward<Args>(args)...);
}

}  // namespace agnav::log
