#include "base/json.h"

#include <algorithm>
#include <vector>

#include "base/redact.h"
#include "base/utf8.h"

namespace agnav {

int JsonDepth(std::string_view text) {
  int depth = 0, deepest = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

Result<Json> ParseJsonBounded(std::string_view text, const std::string& what, int max_depth) {
  const int depth = JsonDepth(text);
  if (depth > max_depth) {
    return Status::InvalidArgument(what + " nests " + std::to_string(depth) +
                                   " levels deep (at most " + std::to_string(max_depth) + ")");
  }
  try {
    return Json::parse(text.begin(), text.end());
  } catch (const Json::exception& e) {
    // The message quotes the bytes it read, cut anywhere: made valid UTF-8.
    std::string m = ValidUtf8(e.what());
    // "[json.exception.parse_error.101] parse error at line 1, column 7: ..." -> from "parse
    // error".
    size_t at = m.find("] ");
    return Status::InvalidArgument(what + " is not valid JSON (" +
                                   (at == std::string::npos ? m : m.substr(at + 2)) + ")");
  } catch (const std::exception& e) {
    return Status::InvalidArgument(what + ": " + ValidUtf8(e.what()));
  }
}

std::string Excerpt(std::string_view text, size_t max_bytes) {
  std::string out;
  for (size_t i = 0; i < text.size() && i < max_bytes; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (text.size() > max_bytes) out += "...";
  return out;
}

std::string DumpJson(const Json& j) {
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

void RedactStrings(Json* j) {
  if (j->is_string()) {
    std::string& s = j->get_ref<std::string&>();
    if (HoldsSecret(s)) s = Redact(s);
    return;
  }
  if (j->is_array()) {
    for (Json& item : *j) RedactStrings(&item);
    return;
  }
  if (!j->is_object()) return;
  std::vector<std::string> renamed;
  for (auto it = j->begin(); it != j->end(); ++it) {
    RedactStrings(&it.value());
    if (HoldsSecret(it.key())) renamed.push_back(it.key());
  }
  for (const std::string& key : renamed) {
    Json value = std::move((*j)[key]);
    j->erase(key);
    (*j)[Redact(key)] = std::move(value);
  }
}

}  // namespace agnav
