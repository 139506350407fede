// An OpenAI-compatible fake server on loopback (cpp-httplib), for the
// tests of the openai policy and of runs against it: each request is
// recorded and answered by the next handler of a script (the last repeats).
#pragma once

#include <httplib.h>

#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "base/config.h"

namespace agnav::testing {

class FakeServer {
 public:
  using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;
  FakeServer();
  ~FakeServer();
  void Script(std::deque<Handler> s);
  std::string base_url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }
  std::vector<std::string> requests();
  std::vector<std::string> auth();

 private:
  httplib::Server server_;
  int port_ = 0;
  std::thread thread_;
  std::mutex mu_;
  std::deque<Handler> script_;
  std::vector<std::string> requests_, auth_;
};

// A handler answering `code` with `body` (and headers).
FakeServer::Handler Respond(int code, Json body, std::map<std::string, std::string> headers = {});

// A chat completion whose one choice is `message` (role added).
Json Completion(Json message, Json usage = {{"prompt_tokens", 1000},
                                            {"completion_tokens", 50},
                                            {"prompt_tokens_details", {{"cached_tokens", 400}}}});

// A tool call of an assistant message.
Json Call(const std::string& id, const std::string& name, const std::string& arguments);

}  // namespace agnav::testing
