#include "cli/command.h"

#include <cstdio>
#include <iostream>

#include "base/log.h"

namespace agnav::cli {

void Bind(CLI::App* cmd, const GlobalFlags& flags, int* exit_code, CommandFn fn) {
  cmd->callback([cmd, &flags, exit_code, fn = std::move(fn)] {
    Result<Outcome> r = fn();
    if (!r.ok()) {
      std::fprintf(stderr, "agnav %s: error: %s\n", cmd->get_name().c_str(),
                   r.status().message().c_str());
      if (flags.json) {
        Json err = {{"ok", false},
                    {"command", cmd->get_name()},
                    {"error", r.status().message()},
                    {"code", Status::CodeName(r.status().code())}};
        std::cout << err.dump() << std::endl;
      }
      *exit_code = kExitError;
      return;
    }
    if (flags.json) {
      Json out = r->summary;
      out["ok"] = r->exit_code == kExitOk;
      std::cout << out.dump() << std::endl;
    }
    *exit_code = r->exit_code;
  });
}

}  // namespace agnav::cli
