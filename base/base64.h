// Base64 (RFC 4648, standard alphabet, padded), for data-URL images.
//
// Thread safety: free functions.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace agnav {

std::string Base64Encode(std::string_view bytes);
// nullopt on a character outside the alphabet or a bad length/padding.
std::optional<std::string> Base64Decode(std::string_view text);

}  // namespace agnav
