#include "base/redact.h"

#include <algorithm>
#include <mutex>
#include <shared_mutex>
#include <vector>

namespace agnav {
namespace {

struct Registry {
  std::shared_mutex mu;
  std::vector<std::string> secrets;
};

Registry& Secrets() {
  static Registry* r = new Registry;  // never destroyed: loggers run at exit
  return *r;
}

bool IsKeyChar(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' ||
         c == '_' || c == '.' || c == '~' || c == '+' || c == '/' || c == '=';
}

// Length of the run of key characters at text[i...].
size_t KeyRun(std::string_view text, size_t i) {
  size_t j = i;
  while (j < text.size() && IsKeyChar(text[j])) ++j;
  return j - i;
}

// Case-insensitive "bearer" at text[i...].
bool BearerAt(std::string_view text, size_t i) {
  static constexpr std::string_view kWord = "bearer";
  if (i + kWord.size() > text.size()) return false;
  for (size_t k = 0; k < kWord.size(); ++k) {
    char c = text[i + k];
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    if (c != kWord[k]) return false;
  }
  return i == 0 || !IsKeyChar(text[i - 1]);
}

// The credential-shaped token at text[i...]: its prefix to keep and total
// length, or 0.
size_t TokenAt(std::string_view text, size_t i, std::string_view* keep) {
  if (BearerAt(text, i)) {
    size_t j = i + 6;
    size_t spaces = 0;
    while (j + spaces < text.size() && (text[j + spaces] == ' ' || text[j + spaces] == '\t')) {
      ++spaces;
    }
    size_t run = KeyRun(text, j + spaces);
    if (spaces > 0 && run >= 1) {
      *keep = text.substr(i, 6 + spaces);
      return 6 + spaces + run;
    }
    return 0;
  }
  if (i > 0 && IsKeyChar(text[i - 1])) return 0;
  if (text.substr(i, 3) == "sk-" && KeyRun(text, i + 3) >= 16) {
    *keep = "sk-";
    return 3 + KeyRun(text, i + 3);
  }
  if (text.substr(i, 4) == "AIza" && KeyRun(text, i + 4) >= 30) {
    *keep = "AIza";
    return 4 + KeyRun(text, i + 4);
  }
  return 0;
}

}  // namespace

void RegisterSecret(std::string_view secret) {
  if (secret.size() < 8) return;
  Registry& r = Secrets();
  std::unique_lock lock(r.mu);
  if (std::find(r.secrets.begin(), r.secrets.end(), secret) == r.secrets.end()) {
    r.secrets.emplace_back(secret);
  }
}

std::string Redact(std::string_view text) {
  std::string out(text);
  {
    Registry& r = Secrets();
    std::shared_lock lock(r.mu);
    for (const std::string& s : r.secrets) {
      for (size_t at = out.find(s); at != std::string::npos; at = out.find(s, at)) {
        out.replace(at, s.size(), "[redacted]");
        at += 10;
      }
    }
  }
  std::string result;
  result.reserve(out.size());
  for (size_t i = 0; i < out.size();) {
    std::string_view keep;
    size_t n = TokenAt(out, i, &keep);
    if (n == 0) {
      result += out[i++];
      continue;
    }
    result += keep;
    result += "[redacted]";
    i += n;
  }
  return result;
}

bool HoldsSecret(std::string_view text) { return Redact(text) != text; }

}  // namespace agnav
