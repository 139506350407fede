// A model's answer, checked before it is cached or used: whatever a server
// (or a damaged cache) holds becomes either a usable assistant message, a
// tool call answered to the model as invalid, or a clean error of that
// request. Nothing here throws.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"

namespace agnav::vlm {

// The calls of one answer that are executed; the rest are answered as
// refused (too many calls in one turn), not asked for again.
inline constexpr int kMaxToolCallsPerAnswer = 64;

// Checks what the harness relies on in an assistant message: an object;
// `content` absent, null, a string or an array; `tool_calls` absent, null
// or an array (each item is judged by ReadToolCalls); `role` absent or a
// string. InvalidArgument naming the problem otherwise.
Status CheckAssistantMessage(const Json& message);

// One chat completion body (HTTP 200) read into the message of its first
// choice, its finish reason and its usage. Corruption when the body is not
// JSON, nests deeper than kMaxJsonDepth, or lacks a well-formed
// choices[0].message.
struct Answer {
  Json message;
  std::string finish_reason;  // "" when absent
  Json usage;                 // NormalizeUsage of the body's usage
};
Result<Answer> ParseChatCompletion(const std::string& body);

// `usage` reduced to counts agnav can add up: prompt_tokens,
// completion_tokens, total_tokens, prompt_tokens_details.cached_tokens and
// completion_tokens_details.reasoning_tokens, each kept only when it is an
// integer in [0, 1e9]; "malformed": true when any present field was not.
// Anything else (missing, null, a string) reads as no usage.
Json NormalizeUsage(const Json& usage);

// One item of `tool_calls`, read without trusting its shape.
struct ToolCallItem {
  std::string id;         // the item's id; a made-up one when it had none, or one
                          // an earlier item of the answer already had
  std::string name;       // "" when missing or not a string
  Json arguments;         // the parsed arguments object (null when `error` is set)
  std::string error;      // why the call is invalid; "" when well-formed
  bool well_formed_item;  // an object with a string id, type and function{name, arguments}
  size_t index = 0;       // in message.tool_calls
};
// Reads the first kMaxToolCallsPerAnswer items of message.tool_calls.
// `fallback_id` prefixes made-up ids ("<prefix>_<i>"): the ids that come
// back are unique and non-empty. Arguments are parsed with the depth bound.
std::vector<ToolCallItem> ReadToolCalls(const Json& message, const std::string& fallback_id);

// The number of items of message.tool_calls past kMaxToolCallsPerAnswer.
size_t RefusedToolCalls(const Json& message);

// The assistant message to put back into the conversation, in a shape the
// provider takes back: `message` verbatim (provider fields such as thought
// signatures go back as received) when it is one already; otherwise a copy
// in which
//   - a malformed call item is rewritten as {id, type, function: {name,
//     arguments: "{}"}}, and a well-formed one whose id was empty or
//     repeated gets its new id, so each is answered by one tool message;
//   - the calls past kMaxToolCallsPerAnswer are left out;
//   - an empty or null tool_calls is left out, and a content without calls
//     that is null, absent or empty (no text, or blank) becomes the refusal
//     text or, without one, kEmptyAnswerText: OpenAI refuses an assistant
//     message with neither on the next turn, and Gemini one with empty
//     parts (400 INVALID_ARGUMENT "contents.parts must not be empty"), which
//     an answer cut at the token budget while thinking is.
Json EchoedMessage(const Json& message, const std::vector<ToolCallItem>& calls);

// What an empty answer is put back into the conversation as (the harness
// then reminds the model of the task).
inline constexpr const char* kEmptyAnswerText =
    "(no answer: this reply ended before any text or tool call)";

// True when an answer has neither a tool call nor any text: a refusal
// (message.refusal), or a null, empty or blank content.
bool IsEmptyAnswer(const Json& message);

}  // namespace agnav::vlm
