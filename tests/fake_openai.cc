#include "tests/fake_openai.h"

#include <chrono>

namespace agnav::testing {

FakeServer::FakeServer() {
  server_.Post("/v1/chat/completions", [this](const httplib::Request& q, httplib::Response& r) {
    Handler h;
    {
      std::lock_guard<std::mutex> lock(mu_);
      requests_.push_back(q.body);
      auth_.push_back(q.get_header_value("Authorization"));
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
