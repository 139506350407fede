#include "tests/fake_batch.h"

#include <algorithm>
#include <chrono>
#include <random>

#include "tests/fake_openai.h"

namespace agnav::testing {

namespace {

Json Error(const std::string& code, const std::string& message) {
  return Json{{"error",
               {{"message", message},
                {"type", "invalid_request_error"},
                {"param", nullptr},
                {"code", code}}}};
}

void Send(httplib::Response& r, int status, const Json& body) {
  r.status = status;
  r.set_content(body.dump(), "application/json");
}

}  // namespace

FakeBatchServer::FakeBatchServer(Model model)
    : model_(std::move(model)), t0_(std::chrono::steady_clock::now()) {
  Routes();
  port_ = server_.bind_to_any_port("127.0.0.1");
  thread_ = std::thread([this] { server_.listen_after_bind(); });
  while (!server_.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

FakeBatchServer::~FakeBatchServer() {
  server_.stop();
  thread_.join();
}

double FakeBatchServer::Now() const {
  if (clock_) return clock_();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
}

void FakeBatchServer::set_clock(std::function<double()> now) {
  std::lock_guard<std::mutex> lock(mu_);
  clock_ = std::move(now);
}

void FakeBatchServer::set_latency_s(double s) {
  std::lock_guard<std::mutex> lock(mu_);
  latency_s_ = s;
}
void FakeBatchServer::set_limits(size_t lines, size_t bytes) {
  std::lock_guard<std::mutex> lock(mu_);
  max_lines_ = lines;
  max_bytes_ = bytes;
}
void FakeBatchServer::ExpireNext(double fraction) {
  std::lock_guard<std::mutex> lock(mu_);
  expire_next_ = fraction;
}
void FakeBatchServer::FailPolls(int n) {
  std::lock_guard<std::mutex> lock(mu_);
  fail_polls_ = n;
}
std::vector<FakeBatchServer::Batch> FakeBatchServer::batches() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<Batch> out;
  for (const State& s : states_) out.push_back(s.batch);
  return out;
}
std::vector<std::string> FakeBatchServer::polls() {
  std::lock_guard<std::mutex> lock(mu_);
  return polls_;
}
std::vector<std::string> FakeBatchServer::online_bodies() {
  std::lock_guard<std::mutex> lock(mu_);
  return online_;
}
int FakeBatchServer::resubmitted() {
  std::lock_guard<std::mutex> lock(mu_);
  return resubmitted_;
}
std::vector<std::string> FakeBatchServer::refusals() {
  std::lock_guard<std::mutex> lock(mu_);
  return refusals_;
}

// The input's lines must be requests of one model to the batch's endpoint,
// each custom_id once; otherwise the batch fails validation.
void FakeBatchServer::Validate(State* s) {
  const std::string& content = files_[s->input_file_id].content;
  std::set<std::string> ids;
  std::string model;
  size_t start = 0;
  for (int line = 1; start < content.size(); ++line) {
    size_t end = content.find('\n', start);
    if (end == std::string::npos) end = content.size();
    const Json j = Json::parse(content.substr(start, end - start), nullptr, false);
    start = end + 1;
    std::string problem;
    if (!j.is_object() || !j.value("custom_id", Json()).is_string() ||
        !j.value("body", Json()).is_object()) {
      problem = "invalid_json_line: not a request line";
    } else if (j.value("method", "") != "POST") {
      problem = "invalid_method: method must be POST";
    } else if (j.value("url", "") != s->endpoint) {
      problem = "invalid_url: the url must be the batch's endpoint " + s->endpoint;
    } else if (!ids.insert(j["custom_id"].get<std::string>()).second) {
      problem = "duplicate_custom_id: custom_id " + j["custom_id"].get<std::string>();
    } else if (!model.empty() && j["body"].value("model", "") != model) {
      problem = "mismatched_model: one model per batch";
    }
    if (!problem.empty()) {
      s->errors = problem + " (line " + std::to_string(line) + ")";
      return;
    }
    model = j["body"].value("model", "");
    s->batch.custom_ids.push_back(j["custom_id"]);
    s->batch.bodies.push_back(j["body"].dump());
  }
}

// Answers `fraction` of the lines (a shuffled choice), the rest batch_expired
// or batch_cancelled; both files shuffled.
void FakeBatchServer::Finish(State* s, double fraction) {
  const std::vector<std::string>& ids = s->batch.custom_ids;
  std::vector<size_t> order(ids.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::mt19937 rng(static_cast<unsigned>(states_.size() * 7919 + ids.size()));
  std::shuffle(order.begin(), order.end(), rng);
  const size_t answered = static_cast<size_t>(fraction * double(ids.size()) + 1e-9);
  std::vector<std::string> out, err;
  int completed = 0, failed = 0;
  for (size_t k = 0; k < order.size(); ++k) {
    const size_t i = order[k];
    Json line = {{"id", "batch_req_" + std::to_string(i)}, {"custom_id", ids[i]}};
    if (k >= answered) {
      const bool expired = s->batch.status == "expired";
      line["response"] = nullptr;
      line["error"] = {{"code", expired ? "batch_expired" : "batch_cancelled"},
                       {"message", expired ? "This request could not be executed before the "
                                             "completion window expired."
                                           : "This request was cancelled with its batch."}};
      err.push_back(line.dump());
      ++failed;
      continue;
    }
    const Json body = Json::parse(s->batch.bodies[i]);
    Json refusal = ProviderRules(body);
    Reply reply = refusal.is_null() ? model_(body) : Reply{400, refusal};
    line["response"] = {{"status_code", reply.status},
                        {"request_id", "req_" + std::to_string(i)},
                        {"body", reply.body}};
    line["error"] = nullptr;
    if (reply.status == 200) {
      out.push_back(line.dump());
      s->batch.answered.insert(ids[i]);
      ++completed;
    } else {
      err.push_back(line.dump());
      ++failed;
    }
  }
  std::shuffle(out.begin(), out.end(), rng);
  std::shuffle(err.begin(), err.end(), rng);
  auto write = [&](const std::vector<std::string>& lines, const char* prefix) {
    if (lines.empty()) return std::string();
    const std::string id = prefix + std::to_string(files_.size());
    for (const std::string& l : lines) files_[id].content += l + "\n";
    return id;
  };
  s->output_file_id = write(out, "file-out-");
  s->error_file_id = write(err, "file-err-");
  s->finished = true;
}

Json FakeBatchServer::BatchJson(State* s) {
  const double t = Now() - s->created_s;
  Batch& b = s->batch;
  if (!s->finished) {
    if (!s->errors.empty()) {
      b.status = t < 0.1 * latency_s_ ? "validating" : "failed";
      if (b.status == "failed") s->finished = true;
    } else if (s->cancelled_s >= 0) {
      b.status = "cancelled";
      Finish(s, std::min(1.0, (s->cancelled_s - s->created_s) / std::max(latency_s_, 1e-3)));
    } else if (t < 0.1 * latency_s_) {
      b.status = "validating";
    } else if (t < latency_s_) {
      b.status = "in_progress";
    } else if (s->expire_fraction >= 0) {
      b.status = "expired";
      Finish(s, s->expire_fraction);
    } else if (!s->finalizing_seen) {
      b.status = "finalizing";
      s->finalizing_seen = true;
    } else {
      b.status = "completed";
      Finish(s, 1.0);
    }
  } else if (b.status == "cancelling") {
    b.status = "cancelled";
  }
  const int total = static_cast<int>(b.custom_ids.size());
  const int done = s->finished ? static_cast<int>(b.answered.size())
                               : static_cast<int>(total * std::min(1.0, t / latency_s_));
  Json j = {{"id", b.id},
            {"object", "batch"},
            {"endpoint", s->endpoint},
            {"input_file_id", s->input_file_id},
            {"completion_window", "24h"},
            {"status", b.status},
            {"output_file_id", s->output_file_id.empty() ? Json() : Json(s->output_file_id)},
            {"error_file_id", s->error_file_id.empty() ? Json() : Json(s->error_file_id)},
            {"request_counts",
             {{"total", total}, {"completed", done}, {"failed", s->finished ? total - done : 0}}},
            {"metadata", s->metadata}};
  if (!s->errors.empty()) {
    j["errors"] = {{"object", "list"},
                   {"data", {{{"code", "invalid_request"}, {"message", s->errors}}}}};
  }
  return j;
}

void FakeBatchServer::Routes() {
  server_.Post("/v1/chat/completions", [this](const httplib::Request& q, httplib::Response& r) {
    const Json body = Json::parse(q.body, nullptr, false);
    {
      std::lock_guard<std::mutex> lock(mu_);
      online_.push_back(q.body);
    }
    Json refusal = ProviderRules(body);
    if (!refusal.is_null()) return Send(r, 400, refusal);
    Reply reply = model_(body);
    Send(r, reply.status, reply.body);
  });
  server_.Post("/v1/files", [this](const httplib::Request& q, httplib::Response& r) {
    std::lock_guard<std::mutex> lock(mu_);
    if (!q.has_file("purpose") || q.get_file_value("purpose").content != "batch" ||
        !q.has_file("file")) {
      refusals_.push_back("no purpose batch or no file");
      return Send(r, 400, Error("invalid_request", "multipart purpose=batch and file required"));
    }
    const std::string content = q.get_file_value("file").content;
    const size_t lines = std::count(content.begin(), content.end(), '\n') +
                         (!content.empty() && content.back() != '\n');
    if (lines > max_lines_ || content.size() > max_bytes_) {
      const Json e = Error("invalid_file", "the file has " + std::to_string(lines) + " lines and " +
                                               std::to_string(content.size()) +
                                               " bytes; a batch input file holds at most " +
                                               std::to_string(max_lines_) + " lines and " +
                                               std::to_string(max_bytes_) + " bytes");
      refusals_.push_back(e.dump());
      return Send(r, 400, e);
    }
    const std::string id = "file-in-" + std::to_string(files_.size());
    files_[id].content = content;
    Send(r, 200,
         {{"id", id},
          {"object", "file"},
          {"bytes", content.size()},
          {"purpose", "batch"},
          {"filename", q.get_file_value("file").filename}});
  });
  server_.Post("/v1/batches", [this](const httplib::Request& q, httplib::Response& r) {
    std::lock_guard<std::mutex> lock(mu_);
    const Json body = Json::parse(q.body, nullptr, false);
    const std::string file = body.is_object() ? body.value("input_file_id", "") : "";
    if (!body.is_object() || !files_.count(file) ||
        body.value("endpoint", "") != "/v1/chat/completions" ||
        body.value("completion_window", "") != "24h") {
      refusals_.push_back(q.body);
      return Send(r, 400,
                  Error("invalid_request",
                        "input_file_id of an uploaded file, endpoint "
                        "/v1/chat/completions and completion_window 24h are required"));
    }
    State s;
    s.batch.id = "batch_" + std::to_string(states_.size() + 1);
    s.batch.status = "validating";
    s.input_file_id = file;
    s.endpoint = body["endpoint"];
    s.created_s = Now();
    s.metadata = body.value("metadata", Json::object());
    s.expire_fraction = expire_next_;
    expire_next_ = -1;
    Validate(&s);
    // Paid twice: a line an earlier batch is working on or answered.
    for (const std::string& id : s.batch.custom_ids) {
      for (const State& e : states_) {
        const bool pending = !e.finished && e.errors.empty();
        if (std::count(e.batch.custom_ids.begin(), e.batch.custom_ids.end(), id) &&
            (pending || e.batch.answered.count(id))) {
          ++resubmitted_;
          break;
        }
      }
    }
    states_.push_back(s);
    Send(r, 200, BatchJson(&states_.back()));
  });
  server_.Get(R"(/v1/batches/([^/]+))", [this](const httplib::Request& q, httplib::Response& r) {
    std::lock_guard<std::mutex> lock(mu_);
    polls_.push_back(q.matches[1]);
    if (fail_polls_ > 0) {
      --fail_polls_;
      return Send(r, 500, Error("server_error", "The server had an error"));
    }
    for (State& s : states_) {
      if (s.batch.id == q.matches[1]) return Send(r, 200, BatchJson(&s));
    }
    Send(r, 404, Error("not_found", "No batch found with id '" + std::string(q.matches[1]) + "'"));
  });
  server_.Post(R"(/v1/batches/([^/]+)/cancel)",
               [this](const httplib::Request& q, httplib::Response& r) {
                 std::lock_guard<std::mutex> lock(mu_);
                 for (State& s : states_) {
                   if (s.batch.id != q.matches[1]) continue;
                   if (!s.finished) {
                     s.cancelled_s = Now();
                     s.batch.status = "cancelling";
                     Json j = BatchJson(&s);  // (cancelled from the next poll on)
                     j["status"] = "cancelling";
                     return Send(r, 200, j);
                   }
                   return Send(r, 200, BatchJson(&s));
                 }
                 Send(r, 404, Error("not_found", "no such batch"));
               });
  server_.Get("/v1/batches", [this](const httplib::Request&, httplib::Response& r) {
    std::lock_guard<std::mutex> lock(mu_);
    Json data = Json::array();
    for (auto it = states_.rbegin(); it != states_.rend() && data.size() < 100; ++it) {
      data.push_back(BatchJson(&*it));
    }
    Send(r, 200, {{"object", "list"}, {"data", data}, {"has_more", false}});
  });
  server_.Get(R"(/v1/files/([^/]+)/content)",
              [this](const httplib::Request& q, httplib::Response& r) {
                std::lock_guard<std::mutex> lock(mu_);
                auto it = files_.find(q.matches[1]);
                if (it == files_.end()) return Send(r, 404, Error("not_found", "no such file"));
                r.status = 200;
                r.set_content(it->second.content, "application/jsonl");
              });
}

}  // namespace agnav::testing
