// agnav's process exit codes (README.md, "Exit codes"): what a command's
// caller (a shell, an array job, the demo's worker pool) may do next.
#pragma once

namespace agnav {

inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 1;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitPartial = 3;  // some work done, some inputs missing/failed
inline constexpr int kExitQuota = 4;    // a quota ran out (API credit, disk): add and rerun
inline constexpr int kExitStopped = 5;  // a stop signal (SIGTERM/SIGUSR1/SIGINT): rerun to resume
// The provider refuses every request as configured (a bad key, an unknown
// model, a refused parameter): fix the config key named and rerun.
inline constexpr int kExitRefused = 6;
// The provider has been unavailable (an outage: connections refused, 5xx,
// 429 storms) for longer than policy.outage_wait_s: nothing was marked
// failed; rerun to resume.
inline constexpr int kExitUnavailable = 7;
// The spending limit (policy.max_cost_usd) was reached: the run stopped
// before a request that could take it past; nothing was marked failed.
// Raise the limit and rerun to resume.
inline constexpr int kExitBudget = 8;

}  // namespace agnav
