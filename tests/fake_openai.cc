#include "tests/fake_openai.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>

namespace agnav::testing {

namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Json Refusal(const std::string& code, const std::string& param, const std::string& message) {
  return Json{{"error",
               {{"message", message},
                {"type", "invalid_request_error"},
                {"param", param.empty() ? Json(nullptr) : Json(param)},
                {"code", code}}}};
}

bool StartsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// The conversation rules every Chat Completions provider enforces.
Json MessageRules(const Json& messages) {
  if (!messages.is_array()) return Refusal("invalid_type", "messages", "messages must be a list");
  std::vector<std::string> open;  // tool_call_ids of the last assistant turn not yet answered
  for (size_t i = 0; i < messages.size(); ++i) {
    const Json& m = messages[i];
    const std::string where = "messages[" + std::to_string(i) + "]";
    const std::string role = m.value("role", "");
    if (role == "tool") {
      const std::string id = m.value("tool_call_id", "");
      auto it = std::find(open.begin(), open.end(), id);
      if (it == open.end()) {
        return Refusal("invalid_value", where,
                       "Invalid parameter: messages with role 'tool' must be a response to a "
                       "preceding message with 'tool_calls'.");
      }
      open.erase(it);
      if (!m["content"].is_string()) {
        return Refusal("invalid_type", where + ".content", "tool messages carry text only");
      }
      continue;
    }
    if (!open.empty()) {
      return Refusal("invalid_value", "messages",
                     "An assistant message with 'tool_calls' must be followed by tool messages "
                     "responding to each 'tool_call_id'. The following tool_call_ids did not "
                     "have response messages: " +
                         open.front());
    }
    if (m.contains("content") && m["content"].is_array()) {
      for (const Json& part : m["content"]) {
        if (part.value("type", "") != "image_url") continue;
        if (role != "user") {
          return Refusal("invalid_value", where + ".content",
                         "Image URLs are only allowed for messages with role 'user'");
        }
        const std::string detail = part["image_url"].value("detail", "auto");
        if (detail != "auto" && detail != "low" && detail != "high") {
          return Refusal("invalid_value", where + ".content.image_url.detail",
                         "Invalid value: '" + detail +
                             "'. Supported values are: 'auto', "
                             "'low', and 'high'.");
        }
      }
    }
    const bool calls = m.contains("tool_calls") && !m["tool_calls"].is_null();
    if (role == "assistant" && calls && m["tool_calls"].is_array() && m["tool_calls"].empty()) {
      return Refusal("empty_array", where + ".tool_calls",
                     "Invalid '" + where +
                         ".tool_calls': empty array. Expected an array with "
                         "minimum length 1, but got an empty array instead.");
    }
    if (role == "assistant" && !calls && (!m.contains("content") || m["content"].is_null())) {
      return Refusal("invalid_value", "messages.[" + std::to_string(i) + "].content",
                     "Invalid value for 'content': expected a string, got null.");
    }
    if (role == "assistant" && calls && m["tool_calls"].is_array()) {
      for (const Json& c : m["tool_calls"]) {
        if (!c.is_object() || !c.contains("id") || !c["id"].is_string() ||
            !c.contains("function") || !c["function"].is_object() ||
            !c["function"].value("arguments", Json()).is_string()) {
          return Refusal("invalid_type", where + ".tool_calls", "a tool call is malformed");
        }
        const std::string id = c["id"];
        if (id.empty() || std::find(open.begin(), open.end(), id) != open.end()) {
          return Refusal("invalid_value", where + ".tool_calls",
                         "Invalid '" + where +
                             ".tool_calls': tool call ids must be unique and "
                             "non-empty ('" +
                             id + "').");
        }
        open.push_back(id);
      }
    }
  }
  return nullptr;
}

}  // namespace

Json ProviderRules(const Json& body) {
  if (!body.is_object()) return Refusal("invalid_json", "", "We could not parse the JSON body");
  if (Json m = MessageRules(body.value("messages", Json())); !m.is_null()) return m;
  const std::string model = body.value("model", "");
  const bool reasoning = StartsWith(model, "gpt-5") || StartsWith(model, "o1") ||
                         StartsWith(model, "o3") || StartsWith(model, "o4");
  if (reasoning) {
    for (const char* p : {"temperature", "top_p"}) {
      if (body.contains(p) && body[p] != 1) {
        return Refusal("unsupported_value", p,
                       std::string("Unsupported value: '") + p + "' does not support " +
                           body[p].dump() +
                           " with this model. Only the default (1) value is "
                           "supported.");
      }
    }
    if (body.contains("max_tokens")) {
      return Refusal("unsupported_parameter", "max_tokens",
                     "Unsupported parameter: 'max_tokens' is not supported with this model. "
                     "Use 'max_completion_tokens' instead.");
    }
    if (body.value("max_completion_tokens", 0) > 128000) {
      return Refusal("invalid_value", "max_completion_tokens",
                     "max_tokens is too large: " + body["max_completion_tokens"].dump() +
                         ". This model supports at most 128000 completion tokens, whereas you "
                         "provided " +
                         body["max_completion_tokens"].dump() + ".");
    }
    const std::string effort = body.value("reasoning_effort", "medium");
    if (effort != "none" && effort != "minimal" && effort != "low" && effort != "medium" &&
        effort != "high" && effort != "xhigh") {
      return Refusal("unsupported_value", "reasoning_effort",
                     "Unsupported value: '" + effort + "' is not supported with this model.");
    }
  }
  if (StartsWith(model, "gemini")) {
    // Gemini's endpoint turns each message into parts and refuses an
    // assistant turn with none (no tool call, no text).
    const Json& messages = body["messages"];
    for (size_t i = 0; i < messages.size(); ++i) {
      const Json& m = messages[i];
      if (m.value("role", "") != "assistant" || m.contains("tool_calls")) continue;
      const Json& c = m.value("content", Json());
      const bool empty = c.is_null() || (c.is_array() && c.empty()) ||
                         (c.is_string() && c.get_ref<const std::string&>().find_first_not_of(
                                               " \t\r\n") == std::string::npos);
      if (empty) {
        return Json::array(
            {{{"error",
               {{"code", 400},
                {"message", "* GenerateContentRequest.contents[" + std::to_string(i) +
                                "].parts: contents.parts must not be empty.\n"},
                {"status", "INVALID_ARGUMENT"}}}}});
      }
    }
  }
  if (StartsWith(model, "gemini-2.5-pro")) {
    const std::string effort = body.value("reasoning_effort", "");
    if (effort == "none" || effort == "minimal") {
      return Json::array({{{"error",
                            {{"code", 400},
                             {"message",
                              "Budget 0 is invalid. This model only works in "
                              "thinking mode."},
                             {"status", "INVALID_ARGUMENT"}}}}});
    }
  }
  return nullptr;
}

FakeServer::FakeServer() {
  const auto t0 = std::chrono::steady_clock::now();
  server_.Post("/v1/chat/completions", [this, t0](const httplib::Request& q, httplib::Response& r) {
    Handler h;
    {
      std::lock_guard<std::mutex> lock(mu_);
      requests_.push_back(q.body);
      arrivals_.push_back(Since(t0));
      auth_.push_back(q.get_header_value("Authorization"));
      if (enforce_rules_) {
        Json refusal = ProviderRules(Json::parse(q.body, nullptr, false));
        if (!refusal.is_null()) {
          refusals_.push_back(refusal.dump());
          r.status = 400;
          r.set_content(refusal.dump(), "application/json");
          return;
        }
      }
      h = script_.size() > 1 ? script_.front() : script_.back();
      if (script_.size() > 1) script_.pop_front();
    }
    h(q, r);
  });
  port_ = server_.bind_to_any_port("127.0.0.1");
  thread_ = std::thread([this] { server_.listen_after_bind(); });
  while (!server_.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

FakeServer::~FakeServer() {
  server_.stop();
  thread_.join();
}

void FakeServer::Script(std::deque<Handler> s) {
  std::lock_guard<std::mutex> lock(mu_);
  script_ = std::move(s);
}

std::vector<std::string> FakeServer::requests() {
  std::lock_guard<std::mutex> lock(mu_);
  return requests_;
}

std::vector<std::string> FakeServer::auth() {
  std::lock_guard<std::mutex> lock(mu_);
  return auth_;
}

std::vector<std::string> FakeServer::refusals() {
  std::lock_guard<std::mutex> lock(mu_);
  return refusals_;
}

std::vector<double> FakeServer::arrivals() {
  std::lock_guard<std::mutex> lock(mu_);
  return arrivals_;
}

FakeServer::Handler EchoAuthorization(int code) {
  return [code](const httplib::Request& q, httplib::Response& r) {
    const std::string auth = q.get_header_value("Authorization");
    r.status = code;
    r.set_header("X-Echo-Authorization", auth);
    r.set_content(Json{{"error",
                        {{"message", "request with Authorization: " + auth + " failed"},
                         {"type", "proxy_error"},
                         {"code", "echo"}}}}
                      .dump(),
                  "application/json");
  };
}

FakeServer::Handler EchoAuthorizationEscaped(int code) {
  return [code](const httplib::Request& q, httplib::Response& r) {
    std::string escaped;
    for (unsigned char c : q.get_header_value("Authorization")) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", c);
      escaped += buf;
    }
    r.status = code;
    if (code == 200) {
      // A depth query on a step's first turn (so the echo goes back in the
      // next request), then stop.
      const Json request = Json::parse(q.body, nullptr, false);
      bool first = true;
      for (const Json& m : request.value("messages", Json::array())) {
        first &= m.value("role", "") != "assistant";
      }
      Json call = first ? Call("q", "query_depth", R"({"points":[{"view":0,"u":0.5,"v":0.7}]})")
                        : Call("s", "stop", "{}");
      Json c = Completion({{"content", "@ECHO@"}, {"tool_calls", {call}}});
      std::string body = c.dump();
      body.replace(body.find("@ECHO@"), 6, "the proxy saw Authorization: " + escaped);
      r.set_content(body, "application/json");
      return;
    }
    r.set_content(R"({"error":{"message":"request with Authorization: )" + escaped +
                      R"( failed","type":"proxy_error","code":"echo"}})",
                  "application/json");
  };
}

FakeServer::Handler QuotaAfter(int answers, FakeServer::Handler then) {
  auto answered = std::make_shared<std::atomic<int>>(0);
  return [answers, answered, then](const httplib::Request& q, httplib::Response& r) {
    if (++*answered > answers) {
      r.status = 429;
      r.set_content(R"({"error":{"message":"quota","code":"insufficient_quota"}})",
                    "application/json");
      return;
    }
    then(q, r);
  };
}

FakeServer::Handler HugeAnswer(size_t bytes) {
  return [bytes](const httplib::Request&, httplib::Response& r) {
    r.status = 200;
    auto sent = std::make_shared<size_t>(0);
    r.set_chunked_content_provider(
        "application/json", [bytes, sent](size_t, httplib::DataSink& sink) {
          static const std::string kChunk(1 << 16, 'x');
          if (*sent == 0) {
            const std::string head = R"({"choices":[{"message":{"content":")";
            sink.write(head.data(), head.size());
          }
          if (*sent < bytes) {
            const size_t n = std::min(kChunk.size(), bytes - *sent);
            if (!sink.write(kChunk.data(), n)) return false;
            *sent += n;
            return true;
          }
          const std::string tail = R"("}}]})";
          sink.write(tail.data(), tail.size());
          sink.done();
          return true;
        });
  };
}

FakeServer::Handler GeminiBadKey(bool nested) {
  Json body =
      Json::array({{{"error",
                     {{"code", 400},
                      {"message", "API key not valid. Please pass a valid API key."},
                      {"status", "INVALID_ARGUMENT"},
                      {"details",
                       {{{"@type", "type.googleapis.com/google.rpc.ErrorInfo"},
                         {"reason", "API_KEY_INVALID"},
                         {"domain", "googleapis.com"},
                         {"metadata", {{"service", "generativelanguage.googleapis.com"}}}},
                        {{"@type", "type.googleapis.com/google.rpc.LocalizedMessage"},
                         {"locale", "en-US"},
                         {"message", "API key not valid. Please pass a valid API key."}}}}}}}});
  if (nested) body = Json{{"error", {{"message", body.dump()}, {"code", 400}}}};
  return Respond(400, body);
}

FakeServer::Handler GeminiQuota(bool per_day) {
  const std::string id = per_day ? "GenerateRequestsPerDayPerProjectPerModel-FreeTier"
                                 : "GenerateRequestsPerMinutePerProjectPerModel-FreeTier";
  const std::string metric =
      "generativelanguage.googleapis.com/generate_content_free_tier_requests";
  return Respond(
      429, Json::array(
               {{{"error",
                  {{"code", 429},
                   {"message",
                    "You exceeded your current quota, please check your plan "
                    "and billing details. For more information on this error, "
                    "head to: https://ai.google.dev/gemini-api/docs/rate-limits."},
                   {"status", "RESOURCE_EXHAUSTED"},
                   {"details",
                    {{{"@type", "type.googleapis.com/google.rpc.QuotaFailure"},
                      {"violations",
                       {{{"quotaMetric", metric},
                         {"quotaId", id},
                         {"quotaDimensions", {{"location", "global"}, {"model", "gemini-2.5-pro"}}},
                         {"quotaValue", "50"}}}}},
                     {{"@type", "type.googleapis.com/google.rpc.Help"},
                      {"links",
                       {{{"description", "Learn more about Gemini API quotas"},
                         {"url", "https://ai.google.dev/gemini-api/docs/rate-limits"}}}}},
                     {{"@type", "type.googleapis.com/google.rpc.RetryInfo"},
                      {"retryDelay", "2s"}}}}}}}}));
}

FakeServer::Handler VllmNoToolParser() {
  return Respond(400, {{"object", "error"},
                       {"message",
                        "\"auto\" tool choice requires --enable-auto-tool-choice and "
                        "--tool-call-parser to be set"},
                       {"type", "BadRequestError"},
                       {"param", nullptr},
                       {"code", 400}});
}

FakeServer::Handler OpenRouterNoCredits() {
  return Respond(402, {{"error",
                        {{"message",
                          "Insufficient credits. Add more using "
                          "https://openrouter.ai/settings/credits"},
                         {"code", 402}}}});
}

FakeServer::Handler Respond(int code, Json body, std::map<std::string, std::string> headers) {
  return [=](const httplib::Request&, httplib::Response& r) {
    r.status = code;
    for (const auto& [k, v] : headers) r.set_header(k, v);
    r.set_content(body.dump(), "application/json");
  };
}

Json Completion(Json message, Json usage) {
  message["role"] = "assistant";
  return Json{{"id", "chatcmpl-1"},
              {"object", "chat.completion"},
              {"choices", {{{"index", 0}, {"finish_reason", "tool_calls"}, {"message", message}}}},
              {"usage", usage}};
}

Json Call(const std::string& id, const std::string& name, const std::string& arguments) {
  return Json{
      {"id", id}, {"type", "function"}, {"function", {{"name", name}, {"arguments", arguments}}}};
}

}  // namespace agnav::testing
