// The prompt templates (agent/prompts/*.txt, built into the binary; a
// config may point harness.prompt_dir at edited copies) and how they are
// filled: {{name}} placeholders replaced from config and episode values. An
// unknown placeholder is an error naming the template.
//
// Thread safety: values.
#pragma once

#include <map>
#include <string>

#include "base/status.h"

namespace agnav::agent {

struct PromptTemplates {
  std::string system;             // the task, the tools and their coordinate conventions
  std::string system_candidates;  // the same for harness.action: candidates
  std::string step;               // per decision step: instruction, step number, history
  std::string reminder;           // after an answer without a tool call

  // From `dir` (system.txt, system_candidates.txt, step.txt, reminder.txt),
  // or the built-in ones when empty.
  static Result<PromptTemplates> Load(const std::string& dir);
};

// Replaces every {{name}} of `text` by values[name]; `origin` names the template in errors.
Result<std::string> FillTemplate(const std::string& text,
                                 const std::map<std::string, std::string>& values,
                                 const std::string& origin);

}  // namespace agnav::agent
