// Stop signals of long commands (agnav run): SIGTERM (Slurm's time limit,
// Kubernetes, docker stop), SIGUSR1 (Slurm's --signal before the limit) and
// SIGINT (Ctrl-C) are recorded, not acted on at once; the run finishes the
// step in hand (waiting for a model call under way), commits it and exits
// with kExitStopped, so the array task can be requeued and resumes where it
// stopped. Model calls under way are waited for jobs.stop_grace_s (under
// every scheduler's grace period), then abandoned; a second stop signal
// abandons them at once (Slurm's SIGTERM at the limit after its USR1); a
// second SIGINT exits at once.
// Nothing committed is lost either way: every step is its own transaction.
//
// Thread safety: StopSignal() may be called from any thread.
#pragma once

namespace agnav {

// Installs the handlers (idempotent).
void InstallStopSignalHandlers();
// 0, or the first stop signal received.
int StopSignal();
// How many stop signals were received.
int StopSignalCount();
// Seconds since the first stop signal (monotonic), or -1 when none came.
double SecondsSinceStopSignal();
// Records `signo` as if it had been received (tests, and callers stopping a run).
void RequestStop(int signo);
// Forgets a received signal (tests; a process that runs again).
void ClearStopSignal();
// "SIGTERM", "SIGUSR1", "SIGINT", else "a stop request".
const char* StopSignalName(int signo);

}  // namespace agnav
