// Text from outside (a server's bytes, a model's tool arguments, a stored
// row written by an older agnav) made valid UTF-8 before agnav builds a
// string of it: nlohmann's dump() throws on invalid UTF-8 (type_error.316),
// and stores, exports and terminals should never carry half a character.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <string_view>

namespace agnav {

// True when `text` is well-formed UTF-8 (no overlong forms, no surrogates,
// nothing above U+10FFFF).
bool IsValidUtf8(std::string_view text);

// `text` with every ill-formed sequence replaced by U+FFFD (one for each
// maximal ill-formed subpart, as Unicode recommends); valid text is
// returned unchanged.
std::string ValidUtf8(std::string_view text);

// ValidUtf8(text) cut to at most `max_bytes` without splitting a character.
std::string Utf8Prefix(std::string_view text, size_t max_bytes);

// `text` with ASCII A-Z lower-cased and every other byte as it is (so
// UTF-8 stays UTF-8, whatever the locale): for extensions, header names
// and keywords.
std::string AsciiLower(std::string text);

}  // namespace agnav
