// Secrets out of every text agnav writes (README: "the key goes into the
// Authorization header only").
//
// The key of an HTTP policy is registered once, when it is read from the
// environment; from then on Redact() replaces it, and anything shaped like
// a credential, in any text before it reaches a log line, stderr, a store,
// a cache or a report:
//   - every registered secret (its exact bytes)  -> "[redacted]"
//   - "Bearer <token>"                            -> "Bearer [redacted]"
//   - sk-... (OpenAI-style, 16+ key characters)   -> "sk-[redacted]"
//   - AIza... (Google API keys, 30+ characters)   -> "AIza[redacted]"
// Servers (proxies, gateways) sometimes echo the Authorization header in an
// error body, so every byte from a server passes through here first.
//
// Thread safety: safe from any thread.
#pragma once

#include <string>
#include <string_view>

namespace agnav {

// Registers `secret` (ignored when shorter than 8 bytes: too likely to
// appear by chance, and no real key is that short).
void RegisterSecret(std::string_view secret);

// `text` with every secret and credential-shaped token replaced.
std::string Redact(std::string_view text);

// True when `text` holds a registered secret or a credential-shaped token.
bool HoldsSecret(std::string_view text);

}  // namespace agnav
