#include "cli/parse.h"

#include <cmath>
#include <cstdlib>
#include <sstream>

namespace agnav::cli {

Result<std::vector<double>> ParseNumbers(const std::string& text, size_t n,
                                         const std::string& flag) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    double v = std::strtod(item.c_str(), &end);
    while (end && *end == ' ') ++end;
    if (item.empty() || !end || *end != '\0' || !std::isfinite(v)) {
      return Status::InvalidArgument(flag + " '" + text + "': '" + item + "' is not a number");
    }
    out.push_back(v);
  }
  if (out.size() != n) {
    return Status::InvalidArgument(flag + " '" + text + "': expected " + std::to_string(n) +
                                   " comma-separated numbers");
  }
  return out;
}

Result<Vec3> ParseVec3(const std::string& text, const std::string& flag) {
  ASSIGN_OR_RETURN(std::vector<double> v, ParseNumbers(text, 3, flag));
  return Vec3(v[0], v[1], v[2]);
}

}  // namespace agnav::cli
