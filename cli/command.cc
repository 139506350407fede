#include "cli/command.h"

#include <cstdio>
#include <iostream>

#include "base/log.h"
#include "base/redact.h"
#include "base/utf8.h"

namespace agnav::cli {

// `text` with control bytes (a NUL from a file cuts a C string short)
// shown as \xNN; newlines and tabs kept.
std::string Printable(const std::string& raw) {
  const std::string text = ValidUtf8(raw);  // a terminal never gets half a character
  std::string out;
  for (unsigned char c : text) {
    if (c < 0x20 && c != '\n' && c != '\t') {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

int ExitCodeFor(const Status& s) {
  switch (s.code()) {
    case Status::Code::kResourceExhausted:
      return kExitQuota;
    case Status::Code::kRefused:
      return kExitRefused;
    case Status::Code::kUnreachable:
      return kExitUnavailable;
    case Status::Code::kOverBudget:
      return kExitBudget;
    case Status::Code::kCancelled:
      return kExitStopped;
    default:
      return kExitError;
  }
}

void Bind(CLI::App* cmd, const GlobalFlags& flags, int* exit_code, CommandFn fn) {
  cmd->callback([cmd, &flags, exit_code, fn = std::move(fn)] {
    Result<Outcome> r = Status::Internal("not run");
    // Nothing escapes a command: a library's exception is a bug, but it ends
    // the command with its message, never with std::terminate.
    try {
      r = fn();
    } catch (const std::exception& e) {
      r = Status::Internal(std::string("internal error: ") + e.what());
    } catch (...) {
      r = Status::Internal("internal error: an unknown exception");
    }
    if (!r.ok()) {
      const std::string message = Printable(Redact(r.status().message()));
      std::fprintf(stderr, "agnav %s: error: %s\n", cmd->get_name().c_str(), message.c_str());
      if (flags.json) {
        Json err = {{"ok", false},
                    {"command", cmd->get_name()},
                    {"error", message},
                    {"code", Status::CodeName(r.status().code())}};
        std::cout << err.dump(-1, ' ', false, Json::error_handler_t::replace) << std::endl;
      }
      *exit_code = ExitCodeFor(r.status());
      return;
    }
    if (flags.json) {
      Json out = r->summary;
      out["ok"] = r->exit_code == kExitOk;
      std::cout << Redact(out.dump(-1, ' ', false, Json::error_handler_t::replace)) << std::endl;
    }
    *exit_code = r->exit_code;
  });
}

void NavMeshFlags::Add(CLI::App* cmd, bool allow_import) {
  cmd->add_option("--nav-config", config_file,
                  "YAML/JSON file of navmesh settings (Habitat's names)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--nav", overrides,
                  "navmesh setting override key=value, e.g. agent_radius_m=0.18");
  if (allow_import) {
    cmd->add_option("--navmesh", import_file,
                    "use this Habitat .navmesh instead of baking one; 'auto': <stem>.navmesh "
                    "beside the first mesh file when it is there (else bake)")
        ->check(CLI::ExistingFile | CLI::IsMember({"auto"}));
  }
  cmd->add_flag("--no-navmesh", none, "do not bake a navmesh (rendering only)");
}

void PrintGeodesicCheck(const ingest::GeodesicCheck& check, const char* indent) {
  const bool mismatch = check.checked > 0 && check.within < check.checked;
  for (const std::string& line : check.Lines()) {
    std::fprintf(stderr, "%s%s%s\n", indent, mismatch ? "warning: " : "", line.c_str());
  }
}

void AddRigSizeFlags(CLI::App* cmd, render::Rig* rig) {
  cmd->add_option("--views", rig->views, "views at yaw offsets 360k/N degrees")
      ->capture_default_str();
  cmd->add_option("--width", rig->camera.width, "pixels")->capture_default_str();
  cmd->add_option("--height", rig->camera.height, "pixels")->capture_default_str();
}

Status NavMeshFlags::Fill(nav::SceneNavOptions* options, bool* bake) const {
  *bake = !none;
  Json root = Json::object();
  std::string origin = "--nav";
  if (!config_file.empty()) {
    ASSIGN_OR_RETURN(root, LoadConfigFile(config_file));
    origin = config_file;
  }
  for (const std::string& o : overrides) RETURN_IF_ERROR(ApplyOverride(&root, o));
  ConfigReader reader(root, origin);
  ASSIGN_OR_RETURN(options->settings, nav::NavMeshSettings::FromConfig(&reader));
  options->import_file = import_beside() ? "" : import_file;
  return Status::Ok();
}

}  // namespace agnav::cli
