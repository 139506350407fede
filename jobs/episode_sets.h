// Which episodes a run takes (the config's `episodes`): `all`, a list of
// ids, the name of an episode set that ships with agnav, or a file of ids.
//
// Built-in sets (jobs/episode_sets/*.txt, compiled in):
//   r2r-ce-val-unseen-100  the 100 R2R-CE val_unseen episodes every
//                          zero-shot paper reports (Open-Nav, SmartWay,
//                          EvoNav, AgenticNav)
//
// Thread safety: pure functions.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "base/status.h"

namespace agnav::jobs {

// The names of the built-in sets.
std::vector<std::string> EpisodeSetNames();

// Ids from text with one id per line ('#' starts a comment, blank lines are
// skipped); errors name `origin` and the line. Duplicates are errors.
Result<std::vector<int64_t>> ParseEpisodeIds(const std::string& text, const std::string& origin);

// The ids a string value of `episodes` names: a built-in set, or else a
// file of ids (a relative path is taken from `config_dir`). Empty for `all`.
Result<std::vector<int64_t>> ResolveEpisodeSet(const std::string& value,
                                               const std::string& config_dir,
                                               const std::string& origin);

}  // namespace agnav::jobs
