// Shared plumbing of the agnav subcommands: global flags, and how a command's
// outcome is reported (one JSON object on stdout with --json, human text on
// stderr, an exit code).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

#include "base/config.h"
#include "base/exit_codes.h"
#include "base/status.h"
#include "ingest/geodesic_check.h"
#include "ingest/synth_apartment.h"
#include "nav/scene_nav.h"
#include "render/camera.h"

namespace agnav::cli {

// The exit code of a failed command's Status.
int ExitCodeFor(const Status& status);

struct GlobalFlags {
  bool json = false;
  std::string log_level = "info";
};

// What a subcommand returns: JSON summary plus exit code.
struct Outcome {
  Json summary = Json::object();
  int exit_code = kExitOk;
};

using CommandFn = std::function<Result<Outcome>()>;

// Registers the callback of `cmd`: runs `fn`, prints its summary (with
// --json) or its error, and stores the exit code in *exit_code.
void Bind(CLI::App* cmd, const GlobalFlags& flags, int* exit_code, CommandFn fn);

void AddSynthCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code);
// `agnav synth`'s work and printing, also the demo's first stage.
Result<Json> RunSynth(const ingest::SynthOptions& options, const std::string& dataset_dir);
void AddIngestCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddDatasetCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddBenchCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddDemoCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddNavCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddRenderCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddRunCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddCacheCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddRescoreCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddExportCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddCompareCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddReportCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddMergeCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddStatusCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code);
void AddImportCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code);
// Prints a split's check against info.geodesic_distance (stderr), each
// line a warning when some episodes differ.
void PrintGeodesicCheck(const ingest::GeodesicCheck& check, const char* indent = "");
// Prints NE, SR, OSR, SPL, nDTW, SDTW, TL and steps of an aggregate
// (stderr), with each metric's 95% interval where `intervals` has one.
void PrintAggregate(const Json& aggregate, const Json& intervals = Json());

// Navmesh flags of the ingest commands: --nav-config FILE.yaml, --nav
// key=value overrides (keys of nav::NavMeshSettings), --navmesh FILE (import
// a Habitat .navmesh), --no-navmesh.
struct NavMeshFlags {
  std::string config_file;
  std::vector<std::string> overrides;
  std::string import_file;
  bool none = false;
  // --navmesh auto: the .navmesh beside the mesh (ingest/ingest.h NavMeshBeside).
  bool import_beside() const { return import_file == "auto"; }
  void Add(CLI::App* cmd, bool allow_import);
  Status Fill(nav::SceneNavOptions* options, bool* bake) const;
};

// The rig size flags of the commands that render: --views, --width, --height.
void AddRigSizeFlags(CLI::App* cmd, render::Rig* rig);

}  // namespace agnav::cli
