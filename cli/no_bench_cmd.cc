// `agnav bench` in a binary built without the benchmarks (-DAGNAV_BENCH=OFF,
// as container/build.sh --demo builds it): an error that says how to build
// them, whatever follows it on the command line.
#include "cli/command.h"

namespace agnav::cli {

void AddBenchCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  CLI::App* bench =
      app->add_subcommand("bench", "benchmarks (not in this build: -DAGNAV_BENCH=OFF)");
  // `agnav bench render --min-seconds 2` reaches the callback: what follows
  // `bench` is its own, not the parent's (no fallthrough).
  bench->fallthrough(false)->prefix_command();
  Bind(bench, flags, exit_code, []() -> Result<Outcome> {
    return Status::Unsupported(
        "this agnav was built without the benchmarks (container/build.sh --demo, "
        "-DAGNAV_BENCH=OFF): run container/build.sh, then agnav bench again");
  });
}

}  // namespace agnav::cli
