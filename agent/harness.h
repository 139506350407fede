// The AgenticNav episode loop (paper section 3, DESIGN.md section 4): per
// decision step render the views, prompt the policy, execute its tool calls
// (query_depth, recall, move_to, stop) over as many turns as it needs, move
// the agent on the navmesh and hand the step to a sink that commits it.
//
// Thread safety: RunEpisode runs one episode on the calling thread; it
// borrows a shared SceneSession, and the caller's query, renderer and
// policy serve only this episode while it runs.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "agent/prompt.h"
#include "agent/tools.h"
#include "base/config.h"
#include "base/status.h"
#include "render/renderer.h"
#include "sim/options.h"
#include "sim/scene_session.h"
#include "store/dataset.h"
#include "store/run_store.h"
#include "vlm/policy.h"

namespace agnav::agent {

// harness.action: how the model moves. kPixel: move_to(view, u, v), the
// paper's action tool. kCandidates: Table 3's waypoint-predictor row; the
// model has move_to_candidate(candidate) over ProposeCandidates' moves,
// numbered on the views and listed in the prompt, instead of move_to
// ("move_to" in `tools` stands for it).
enum class ActionMode { kPixel, kCandidates };
inline constexpr EnumName<ActionMode> kActionModes[] = {{ActionMode::kPixel, "pixel"},
                                                        {ActionMode::kCandidates, "candidates"}};
// harness.history: what the step text says of earlier steps. kNone (the
// paper's: its memory is the map image and recall, the prompt does not grow
// with the episode) or kActions (agnav's option: one line per earlier step,
// "step 3: turned -20 deg and walked 1.50 m").
enum class HistoryMode { kNone, kActions };
inline constexpr EnumName<HistoryMode> kHistoryModes[] = {{HistoryMode::kNone, "none"},
                                                          {HistoryMode::kActions, "actions"}};
// harness.image_detail: image_url.detail of every image sent; kUnset sends
// none. At OpenAI a 512x512 image costs 85 tokens at low and about 765 at high.
enum class ImageDetail { kUnset, kAuto, kLow, kHigh };
inline constexpr EnumName<ImageDetail> kImageDetails[] = {
    {ImageDetail::kAuto, "auto"}, {ImageDetail::kLow, "low"}, {ImageDetail::kHigh, "high"}};

// The `harness:` section (and the `sim:` one it runs on). Everything in it
// changes what the model is sent: all of it is part of the run's identity.
struct HarnessConfig {
  sim::SimOptions sim;  // `sim:`, read by sim/ (the rig and episode limits)
  ToolConfig tools;
  int max_turns_per_step = 8;  // policy turns per decision step, [1, 64]
  // Images C_t keeps for recall, [0, 100000]; -1 = views x max_decisions,
  // the whole episode (RecallCapacity).
  int recall_cache = -1;
  // Ablation switches (the paper's Table 3): which tools the model has, and
  // what the step prompt shows.
  std::vector<std::string> enabled_tools = {"query_depth", "recall", "move_to", "stop"};
  bool images = true;         // the RGB views (JPEG)
  bool depth_images = false;  // the depth views too (PNG, 0-depth_range_m as 255-0)
  // The depth sensor's range (render.max_depth_m), for what the prompts say
  // of depth images; set by the run from its render options.
  double depth_range_m = 10.0;
  bool map_image = true;  // B_t (PNG)
  int jpeg_quality = 90;  // [1, 100]
  int map_size_px = 384;  // [64, 4096]
  ImageDetail image_detail = ImageDetail::kUnset;
  std::string prompt_dir;   // edited templates; empty = the built-in agent/prompts
  PromptTemplates prompts;  // loaded by FromConfig (built-in by default)
  ActionMode action = ActionMode::kPixel;
  CandidateOptions candidates;  // kCandidates only
  HistoryMode history = HistoryMode::kNone;

  const render::Rig& rig() const { return sim.rig; }
  bool HasTool(const std::string& name) const;
  bool with_candidates() const { return action == ActionMode::kCandidates; }
  const char* image_detail_name() const { return NameOf<ImageDetail>(kImageDetails, image_detail); }
  int RecallCapacity() const {
    return recall_cache < 0 ? sim.rig.views * sim.max_decisions : recall_cache;
  }
  // The prompts of this run, assembled from the templates so that they name
  // only the tools and inputs it has (agent/prompt.h).
  Result<std::string> SystemPrompt() const;
  Result<std::string> Reminder() const;
  // The step text of `step` ("" instruction and history when checking).
  Result<std::string> StepText(const std::string& instruction, int step,
                               const std::string& history) const;

  Status Validate() const;
  // {sim, harness}: the two sections the harness runs on.
  Json ToJson() const;
  // Reads `harness` (the tool constants, turn limit, ablation switches and
  // prompts) over the run's `sim` options and validates; the caller
  // finishes `harness`.
  static Result<HarnessConfig> FromConfig(const sim::SimOptions& sim, ConfigReader* harness);
};

// Where a step's time goes (seconds, summed over the episode): the
// harness's own stages, the policy, and the sink.
struct StepTimings {
  double render_s = 0;  // RenderInto
  // Per view, in parallel on the render threads: the safety check's
  // body-height points (BodyPoints), JPEG views, depth PNGs.
  double views_s = 0;
  double map_s = 0;     // B_t
  double tools_s = 0;   // executing the tool calls, motion and path distances included
  double policy_s = 0;  // the policy's answers (a VLM call, a cache lookup, the oracle)
  double sink_s = 0;    // committing the step
  Json ToJson() const;
};

struct EpisodeResult {
  std::string end_reason;  // stop | max_decisions | max_actions
  int decision_steps = 0;
  int actions = 0;  // low-level actions, STOP included
  bool called_stop = false;
  Json counters = Json::object();  // tool calls by name, invalid calls, reminders, reselects...
  StepTimings timings;
};

using StepSink = std::function<Status(const store::StepRecord&)>;

// Runs `episode` in `session` with `policy`, moving the agent through
// `query` (the calling thread's, over session.navmesh()); every finished
// decision step goes to `sink` (a commit) before the next starts. An error
// from the policy or the sink ends the episode with that error.
Result<EpisodeResult> RunEpisode(const sim::SceneSession& session, const nav::NavQuery& query,
                                 const store::Episode& episode, const HarnessConfig& config,
                                 vlm::Policy* policy, render::Renderer* renderer,
                                 const StepSink& sink);

// The tool schemas sent to the model (OpenAI "tools" array).
Json ToolSchemas(const HarnessConfig& config);

}  // namespace agnav::agent
