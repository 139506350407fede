#include "vlm/answer.h"

#include <set>

#include "base/json.h"
#include "base/utf8.h"

namespace agnav::vlm {

Status CheckAssistantMessage(const Json& m) {
  if (!m.is_object()) return Status::InvalidArgument("the message is not an object");
  if (m.contains("role") && !m["role"].is_string()) {
    return Status::InvalidArgument("message.role is not a string");
  }
  if (m.contains("content")) {
    const Json& c = m["content"];
    if (!c.is_null() && !c.is_string() && !c.is_array()) {
      return Status::InvalidArgument("message.content is neither text, null nor a list of parts");
    }
  }
  if (m.contains("tool_calls")) {
    const Json& t = m["tool_calls"];
    if (!t.is_null() && !t.is_array()) {
      return Status::InvalidArgument("message.tool_calls is not a list");
    }
  }
  return Status::Ok();
}

Json NormalizeUsage(const Json& usage) {
  Json out = Json::object();
  if (!usage.is_object()) return out;
  bool malformed = false;
  auto count = [&](const Json& from, const char* key, Json* into) {
    if (!from.is_object() || !from.contains(key) || from[key].is_null()) return;
    const Json& v = from[key];
    const bool ok = (v.is_number_integer() || v.is_number_unsigned()) && v.get<double>() >= 0 &&
                    v.get<double>() <= 1e9;
    if (ok) {
      (*into)[key] = v.get<int64_t>();
    } else {
      malformed = true;
    }
  };
  for (const char* key : {"prompt_tokens", "completion_tokens", "total_tokens"}) {
    count(usage, key, &out);
  }
  for (const auto& [group, key] : {std::pair{"prompt_tokens_details", "cached_tokens"},
                                   std::pair{"completion_tokens_details", "reasoning_tokens"}}) {
    if (!usage.contains(group) || usage[group].is_null()) continue;
    if (!usage[group].is_object()) {
      malformed = true;
      continue;
    }
    Json details = Json::object();
    count(usage[group], key, &details);
    if (!details.empty()) out[group] = details;
  }
  if (malformed) out["malformed"] = true;
  return out;
}

Result<Answer> ParseChatCompletion(const std::string& body) {
  auto parsed = ParseJsonBounded(body, "the body");
  if (!parsed.ok()) {
    return Status::InvalidArgument(parsed.status().message() + "; it begins '" + Excerpt(body, 80) +
                                   "'");
  }
  const Json& j = *parsed;
  if (!j.is_object()) return Status::InvalidArgument("the body is not a JSON object");
  if (!j.contains("choices") || !j["choices"].is_array() || j["choices"].empty()) {
    return Status::InvalidArgument("the body has no choices");
  }
  const Json& choice = j["choices"][0];
  if (!choice.is_object() || !choice.contains("message")) {
    return Status::InvalidArgument("choices[0] has no message");
  }
  RETURN_IF_ERROR(CheckAssistantMessage(choice["message"]).WithContext("choices[0]"));
  Answer a;
  a.message = choice["message"];
  if (!a.message.contains("role")) a.message["role"] = "assistant";
  if (choice.contains("finish_reason") && choice["finish_reason"].is_string()) {
    a.finish_reason = choice["finish_reason"].get<std::string>();
  }
  a.usage = NormalizeUsage(j.contains("usage") ? j["usage"] : Json());
  return a;
}

namespace {

// "fly" -> fly; a long or odd name shortened for messages.
std::string Shown(const std::string& name) { return Excerpt(name, 64); }

// A content that says nothing: null, no text or only blanks, no parts.
bool IsBlank(const Json& c) {
  if (c.is_string()) {
    return c.get_ref<const std::string&>().find_first_not_of(" \t\r\n") == std::string::npos;
  }
  return c.is_null() || (c.is_array() && c.empty());
}

}  // namespace

std::vector<ToolCallItem> ReadToolCalls(const Json& message, const std::string& fallback_id) {
  std::vector<ToolCallItem> out;
  if (!message.is_object() || !message.contains("tool_calls") ||
      !message["tool_calls"].is_array()) {
    return out;
  }
  const Json& calls = message["tool_calls"];
  std::set<std::string> seen;
  for (size_t i = 0; i < calls.size() && i < kMaxToolCallsPerAnswer; ++i) {
    const Json& c = calls[i];
    ToolCallItem item;
    item.index = i;
    item.arguments = nullptr;
    item.well_formed_item = false;
    const std::string made_up = fallback_id + "_" + std::to_string(i);
    if (!c.is_object()) {
      item.id = made_up;
      seen.insert(item.id);
      item.error = "tool call " + std::to_string(i) + " is not an object";
      out.push_back(std::move(item));
      continue;
    }
    // (Json::empty() is false for every string: the text is what counts.)
    const bool has_id =
        c.contains("id") && c["id"].is_string() && !c["id"].get_ref<const std::string&>().empty();
    item.id = has_id ? c["id"].get<std::string>() : made_up;
    const bool own_id = has_id && item.id.size() <= 256;
    if (!own_id) item.id = made_up;
    // Each tool message answers one call: an id seen before gets a new one.
    while (seen.count(item.id)) item.id += "_" + std::to_string(i);
    seen.insert(item.id);
    const Json* fn = c.contains("function") && c["function"].is_object() ? &c["function"] : nullptr;
    if (fn != nullptr && fn->contains("name") && (*fn)["name"].is_string()) {
      item.name = (*fn)["name"].get<std::string>();
      if (item.name.size() > 128) item.name = Utf8Prefix(item.name, 128);  // whole characters
    }
    const bool args_text =
        fn != nullptr && fn->contains("arguments") && (*fn)["arguments"].is_string();
    item.well_formed_item = own_id && fn != nullptr && fn->contains("name") &&
                            (*fn)["name"].is_string() && args_text &&
                            (!c.contains("type") || c["type"].is_string());
    if (fn == nullptr) {
      item.error = "tool call '" + Shown(item.id) + "' has no function object";
    } else if (!fn->contains("name") || !(*fn)["name"].is_string()) {
      item.error = "tool call '" + Shown(item.id) + "': function.name must be a string";
    } else if (!args_text) {
      item.error = "tool call '" + Shown(item.id) + "' (" + Shown(item.name) +
                   "): function.arguments must be a JSON text (a string)";
    } else {
      const std::string& text = (*fn)["arguments"].get_ref<const std::string&>();
      auto args = ParseJsonBounded(text.empty() ? std::string("{}") : text, "arguments");
      if (!args.ok()) {
        item.error = args.status().message();
      } else {
        item.arguments = std::move(*args);
      }
    }
    out.push_back(std::move(item));
  }
  return out;
}

size_t RefusedToolCalls(const Json& message) {
  if (!message.is_object() || !message.contains("tool_calls")) return 0;
  const Json& t = message["tool_calls"];
  return t.is_array() && t.size() > kMaxToolCallsPerAnswer ? t.size() - kMaxToolCallsPerAnswer : 0;
}

bool IsEmptyAnswer(const Json& message) {
  if (!message.is_object()) return true;
  const Json& t = message.value("tool_calls", Json());
  if (t.is_array() && !t.empty()) return false;
  return IsBlank(message.value("content", Json()));
}

Json EchoedMessage(const Json& message, const std::vector<ToolCallItem>& calls) {
  if (!message.is_object()) return Json{{"role", "assistant"}, {"content", kEmptyAnswerText}};
  const Json& t = message.value("tool_calls", Json());
  const bool has_calls = t.is_array() && !t.empty();
  if (!has_calls) {
    const bool content_ok = message.contains("content") && !IsBlank(message["content"]);
    if (content_ok && !message.contains("tool_calls")) return message;
    Json out = message;
    out.erase("tool_calls");  // [] or null: refused as an empty list
    if (!content_ok) {
      const Json& refusal = message.value("refusal", Json());
      out["content"] = refusal.is_string() && !IsBlank(refusal) ? refusal : Json(kEmptyAnswerText);
    }
    return out;
  }
  bool verbatim = RefusedToolCalls(message) == 0;
  for (const ToolCallItem& c : calls) {
    verbatim &= c.well_formed_item && t[c.index]["id"] == c.id;
  }
  if (verbatim) return message;
  Json out = message;
  Json rewritten = Json::array();
  for (const ToolCallItem& c : calls) {
    if (c.well_formed_item) {
      rewritten.push_back(t[c.index]);
      rewritten.back()["id"] = c.id;  // unique (an empty or repeated one was replaced)
      continue;
    }
    rewritten.push_back(
        {{"id", c.id},
         {"type", "function"},
         {"function", {{"name", c.name.empty() ? "invalid" : c.name}, {"arguments", "{}"}}}});
  }
  out["tool_calls"] = rewritten;
  return out;
}

}  // namespace agnav::vlm
