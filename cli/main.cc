// agnav: zero-shot VLN-CE evaluator. Subcommands live in cli/*_cmd.cc and call
// into the stage libraries; this file only wires them up.
#include <CLI/CLI.hpp>

#include <malloc.h>

#include <cstdio>

#include "base/log.h"
#include "base/redact.h"
#include "cli/command.h"

int main(int argc, char** argv) {
  using namespace agnav;
  // Keep freed memory in the process: every decision step allocates and
  // frees buffers of a few MB (images, requests), and glibc's default of
  // returning them to the kernel page-faults them in again each time (a map
  // image took 3.6 ms instead of 0.9 on the project's VMs).
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  CLI::App app{"agnav: zero-shot vision-and-language navigation evaluator (VLN-CE)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "agnav 0.1.0");
  cli::GlobalFlags flags;
  app.add_flag("--json", flags.json, "print one machine-readable JSON object on stdout");
  app.add_option("--log-level", flags.log_level, "trace|debug|info|warn|error|off")
      ->capture_default_str();
  app.fallthrough();
  app.parse_complete_callback([&] {
    auto level = log::ParseLevel(flags.log_level);
    // A bad level is a usage error (exit 2), like any other bad flag.
    if (!level.ok()) throw CLI::ValidationError("--log-level", level.status().message());
    log::Init(*level);
  });
  int exit_code = agnav::kExitOk;
  cli::AddSynthCommand(&app, flags, &exit_code);
  cli::AddIngestCommands(&app, flags, &exit_code);
  cli::AddDatasetCommands(&app, flags, &exit_code);
  cli::AddBenchCommands(&app, flags, &exit_code);
  cli::AddDemoCommand(&app, flags, &exit_code);
  cli::AddNavCommands(&app, flags, &exit_code);
  cli::AddRenderCommand(&app, flags, &exit_code);
  cli::AddRunCommand(&app, flags, &exit_code);
  cli::AddMergeCommand(&app, flags, &exit_code);
  cli::AddStatusCommand(&app, flags, &exit_code);
  cli::AddCacheCommands(&app, flags, &exit_code);
  cli::AddRescoreCommand(&app, flags, &exit_code);
  cli::AddExportCommand(&app, flags, &exit_code);
  cli::AddCompareCommand(&app, flags, &exit_code);
  cli::AddReportCommand(&app, flags, &exit_code);
  cli::AddImportCommands(&app, flags, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? 0 : agnav::kExitUsage;
  } catch (const std::exception& e) {
    // Commands catch their own (cli/command.cc); this is the last net.
    std::fprintf(stderr, "agnav: internal error: %s\n", Redact(e.what()).c_str());
    return agnav::kExitError;
  } catch (...) {
    std::fprintf(stderr, "agnav: internal error: an unknown exception\n");
    return agnav::kExitError;
  }
  return exit_code;
}
