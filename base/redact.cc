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

char Lower(char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; }

// Case-insensitive `word` at text[i...].
bool WordAt(std::string_view text, size_t i, std::string_view word) {
  if (i + word.size() > text.size()) return false;
  for (size_t k = 0; k < word.size(); ++k) {
    if (Lower(text[i + k]) != word[k]) return false;
  }
  return true;
}

// A character that ends a URL's user information or a query value.
bool EndsUrlPart(char c) {
  return c == '/' || c == '?' || c == '#' || c == '@' || c == '&' || c == ' ' || c == '\t' ||
         c == '\n' || c == '\r' || c == '"' || c == '\'' || c == '<' || c == '>' || c == '\\' ||
         c == ',' || c == ';' || c == '}' || c == ']' || c == ')';
}

// Query parameters whose value is a credential (Google's ?key=, signed URLs).
constexpr std::string_view kSecretParams[] = {"key",          "api_key",  "apikey",   "api-key",
                                              "access_token", "token",    "password", "secret",
                                              "sig",          "signature"};

// The credential-shaped token at text[i...]: its prefix to keep and total
// length, or 0.
size_t TokenAt(std::string_view text, size_t i, std::string_view* keep) {
  if (WordAt(text, i, "bearer") && (i == 0 || !IsKeyChar(text[i - 1]))) {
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
  // https://user:password@host -> https://[redacted]@host
  if (text.substr(i, 3) == "://") {
    size_t j = i + 3;
    while (j < text.size() && !EndsUrlPart(text[j])) ++j;
    if (j < text.size() && text[j] == '@' && j > i + 3) {
      *keep = "://";
      return j - i;
    }
    return 0;
  }
  // ?key=VALUE or &token=VALUE -> ?key=[redacted]
  if (text[i] == '?' || text[i] == '&') {
    for (std::string_view p : kSecretParams) {
      if (!WordAt(text, i + 1, p) || i + 1 + p.size() >= text.size() ||
          text[i + 1 + p.size()] != '=') {
        continue;
      }
      size_t j = i + 2 + p.size();
      while (j < text.size() && !EndsUrlPart(text[j])) ++j;
      if (j == i + 2 + p.size()) return 0;
      *keep = text.substr(i, 2 + p.size());
      return j - i;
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

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  c = Lower(c);
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

// `raw` with the JSON string escapes that can spell a key decoded (\/ and
// \uXXXX of an ASCII character), so that a key echoed JSON-escaped
// ("\u0073k-...") is found; from[i] is where decoded byte i starts in raw
// (from[size] = raw.size()).
struct Decoded {
  std::string text;
  std::vector<size_t> from;
};

Decoded Decode(std::string_view raw) {
  Decoded d;
  d.text.reserve(raw.size());
  d.from.reserve(raw.size() + 1);
  for (size_t i = 0; i < raw.size();) {
    d.from.push_back(i);
    if (raw[i] == '\\' && i + 1 < raw.size() && raw[i + 1] == '/') {
      d.text += '/';
      i += 2;
      continue;
    }
    if (raw[i] == '\\' && i + 5 < raw.size() && raw[i + 1] == 'u') {
      int v = 0;
      bool hex = true;
      for (size_t k = 2; k < 6; ++k) {
        const int h = HexValue(raw[i + k]);
        hex &= h >= 0;
        v = v * 16 + std::max(h, 0);
      }
      if (hex && v >= 0x20 && v < 0x7f) {
        d.text += static_cast<char>(v);
        i += 6;
        continue;
      }
    }
    d.text += raw[i++];
  }
  d.from.push_back(raw.size());
  return d;
}

// Every registered secret in `text` (decoded) replaced.
std::string RedactSecrets(std::string_view raw) {
  Registry& r = Secrets();
  std::shared_lock lock(r.mu);
  if (r.secrets.empty()) return std::string(raw);
  const Decoded d = Decode(raw);
  // Decoded ranges to replace, in order, not overlapping.
  std::vector<std::pair<size_t, size_t>> ranges;
  for (const std::string& s : r.secrets) {
    for (size_t at = d.text.find(s); at != std::string::npos; at = d.text.find(s, at + s.size())) {
      ranges.emplace_back(at, at + s.size());
    }
  }
  if (ranges.empty()) return std::string(raw);
  std::sort(ranges.begin(), ranges.end());
  std::string out;
  out.reserve(raw.size());
  size_t i = 0;  // decoded position written up to
  for (auto [a, b] : ranges) {
    if (b <= i) continue;
    a = std::max(a, i);
    out.append(raw.substr(d.from[i], d.from[a] - d.from[i]));
    out += "[redacted]";
    i = b;
  }
  out.append(raw.substr(d.from[i]));
  return out;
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
  const std::string out = RedactSecrets(text);
  const Decoded d = Decode(out);
  std::string result;
  result.reserve(out.size());
  const std::string_view raw(out);
  for (size_t i = 0; i < d.text.size();) {
    std::string_view keep;
    const size_t n = TokenAt(d.text, i, &keep);
    if (n == 0) {
      result.append(raw.substr(d.from[i], d.from[i + 1] - d.from[i]));
      ++i;
      continue;
    }
    result.append(raw.substr(d.from[i], d.from[i + keep.size()] - d.from[i]));
    result += "[redacted]";
    i += n;
  }
  return result;
}

bool HoldsSecret(std::string_view text) { return Redact(text) != text; }

}  // namespace agnav
