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
//   - URL user information (https://user:pw@host) -> "://[redacted]@host"
//   - a credential query value (?key=, &token=, access_token, api_key,
//     password, secret, sig, signature)            -> "?key=[redacted]"
// Each is found in the text as written and with its JSON string escapes
// decoded ("\u0073k-...", "\/"), so a proxy that echoes the key escaped
// does not get it past; the escapes around what is kept are left as they
// were. Servers (proxies, gateways) sometimes echo the Authorization header
// in an error body, so every byte from a server passes through here first,
// and every string decoded from a server's JSON again (RedactStrings,
// base/json.h).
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
