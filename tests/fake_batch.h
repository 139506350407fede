// A fake of the provider's Batch API on loopback (cpp-httplib), following
// the real one's rules (shared/reference/vlm_api_and_cluster.md section
// 3.7): POST /v1/files (multipart, purpose batch), POST /v1/batches, GET
// /v1/batches/{id} through the lifecycle validating -> in_progress ->
// finalizing -> completed (or failed, expired, cancelling -> cancelled),
// GET /v1/batches (the latest, newest first), POST /v1/batches/{id}/cancel
// and GET /v1/files/{id}/content. Output and error files are written in a
// shuffled order. It refuses an input file over its limits (400), fails a
// batch whose lines are malformed, repeat a custom_id, name another url
// than the batch's endpoint or another model, and answers each line as the
// online endpoint (POST /v1/chat/completions, also served) would: the
// same Model, the same ProviderRules.
//
// Thread safety: internally locked.
#pragma once

#include <httplib.h>

#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "base/config.h"

namespace agnav::testing {

class FakeBatchServer {
 public:
  struct Reply {
    int status = 200;
    Json body;  // a chat completion for a 200, an error body otherwise
  };
  // The model: a function of the request body (so online and batch answer alike).
  using Model = std::function<Reply(const Json& body)>;
  explicit FakeBatchServer(Model model);
  ~FakeBatchServer();
  std::string base_url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }

  // From creation to finalizing (the first tenth validating); default 0.3 s.
  void set_latency_s(double s);
  // The server's clock (seconds), for a run on a virtual clock whose sleeps
  // advance it (VirtualClock); default: the real one since construction.
  void set_clock(std::function<double()> now);
  // Input files with more lines or bytes are refused (default 50,000 and 200 MB).
  void set_limits(size_t max_lines, size_t max_bytes);
  // The next batch created expires at its latency with this fraction of its
  // lines answered; the rest go to its error file as batch_expired.
  void ExpireNext(double fraction);
  // The next n polls of a batch answer 500.
  void FailPolls(int n);

  struct Batch {
    std::string id, status;
    std::vector<std::string> custom_ids;  // its input lines', in input order
    std::vector<std::string> bodies;      // the request bodies, as sent
    std::set<std::string> answered;       // custom_ids answered 200 (once it ended)
  };
  std::vector<Batch> batches();              // in creation order
  std::vector<std::string> polls();          // ids of GET /v1/batches/{id}, in order
  std::vector<std::string> online_bodies();  // POST /v1/chat/completions bodies
  // Lines of later batches whose custom_id an earlier batch was still
  // working on or had answered: requests paid for twice.
  int resubmitted();
  std::vector<std::string> refusals();  // error bodies of refused uploads and creates

 private:
  struct File {
    std::string content;
  };
  struct State {
    Batch batch;
    std::string input_file_id, output_file_id, error_file_id, errors, endpoint;
    double created_s = 0, expire_fraction = -1, cancelled_s = -1;
    bool finalizing_seen = false, finished = false;
    Json metadata;
  };
  void Routes();
  Json BatchJson(State* s);  // advances s's lifecycle to now (REQUIRES: mu_ held)
  void Validate(State* s);
  void Finish(State* s, double fraction);
  double Now() const;

  Model model_;
  httplib::Server server_;
  int port_ = 0;
  std::thread thread_;
  std::mutex mu_;
  std::map<std::string, File> files_;
  std::vector<State> states_;
  std::vector<std::string> polls_, online_, refusals_;
  double latency_s_ = 0.3, expire_next_ = -1;
  size_t max_lines_ = 50000, max_bytes_ = size_t{200} << 20;
  int fail_polls_ = 0, resubmitted_ = 0;
  std::chrono::steady_clock::time_point t0_;
  std::function<double()> clock_;  // set_clock's; null: t0_ and the real clock
};

}  // namespace agnav::testing
