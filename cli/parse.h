// Flag value parsing shared by the subcommands.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "base/geometry.h"
#include "base/status.h"

namespace agnav::cli {

// "x,y,z" (or with spaces) -> three finite numbers; errors name the flag.
Result<Vec3> ParseVec3(const std::string& text, const std::string& flag);
// "a,b,c,..." -> exactly `n` finite numbers.
Result<std::vector<double>> ParseNumbers(const std::string& text, size_t n,
                                         const std::string& flag);

}  // namespace agnav::cli
