// The prompt templates (agent/prompts/*.txt, built into the binary; a
// config may point harness.prompt_dir at edited copies) and how they are
// filled: {{name}} placeholders replaced from config and episode values. An
// unknown placeholder is an error naming the template.
//
// The system prompt is assembled from pieces, so that it names only what a
// run has (Table 3's ablations must not tell the model about a tool or an
// image it lacks): system.txt holds {{inputs}} and {{tools}}, filled from
// input_<name>.txt (map, depth, candidates) and tool_<name>.txt (one per
// enabled tool). reminder.txt lists the enabled tools' names; step.txt
// holds the instruction, the step number and, only with harness.history:
// actions, a line of earlier moves.
//
// Thread safety: values.
#pragma once

#include <map>
#include <string>

#include "base/status.h"

namespace agnav::agent {

struct PromptTemplates {
  // name (file name without .txt) -> text: system, step, reminder,
  // input_map, input_depth, input_candidates, tool_query_depth,
  // tool_query_depth_candidates, tool_recall, tool_move_to,
  // tool_move_to_candidate, tool_stop.
  std::map<std::string, std::string> texts;

  // The built-in templates, each replaced by <dir>/<name>.txt where `dir`
  // (harness.prompt_dir, may be empty) has one.
  static Result<PromptTemplates> Load(const std::string& dir);
  // The template `name`; InvalidArgument when there is none.
  Result<std::string> Get(const std::string& name) const;
};

// Replaces every {{name}} of `text` by values[name]; `origin` names the template in errors.
Result<std::string> FillTemplate(const std::string& text,
                                 const std::map<std::string, std::string>& values,
                                 const std::string& origin);

}  // namespace agnav::agent
