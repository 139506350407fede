// JSON from outside (model answers, tool arguments, stored rows), parsed
// with bounds: nlohmann's parser is iterative, but dump(), comparison and
// copies recurse, so a document nested 100,000 deep parses and then
// overflows the stack where it is used. ParseJsonBounded refuses such a
// document before it is built.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <string_view>

#include "base/config.h"
#include "base/status.h"

namespace agnav {

inline constexpr int kMaxJsonDepth = 64;

// The deepest nesting of arrays and objects in `text` (strings skipped;
// text that is not JSON still gets a number, the parser then refuses it).
int JsonDepth(std::string_view text);

// Parses `text` as one JSON value. InvalidArgument naming `what` when it
// is not JSON (not UTF-8, truncated, trailing bytes) or nests deeper than
// `max_depth`; never throws.
Result<Json> ParseJsonBounded(std::string_view text, const std::string& what,
                              int max_depth = kMaxJsonDepth);

// The first `max_bytes` of `text` for a message, with "..." when cut, and
// bytes that are not printable ASCII shown as '?'.
std::string Excerpt(std::string_view text, size_t max_bytes = 120);

// j.dump() that never throws: a string that is not valid UTF-8 (agnav
// makes every string from outside valid, base/utf8.h, so only a row an
// older build stored can hold one) is written with U+FFFD in its place.
// For valid text, the same bytes as dump().
std::string DumpJson(const Json& j);

// Redact (base/redact.h) applied to every string of `j`, keys included:
// what a server sent, once decoded, may spell a key its raw bytes hid.
void RedactStrings(Json* j);

}  // namespace agnav
