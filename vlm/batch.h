// policy.mode: batch: the requests of every episode in flight go to the
// Batch API together, in rounds (vlm/batch_api.h). Each episode runs on
// its own thread as online; its policy's Respond blocks in BatchRounds::Ask
// until its round ends. A round starts when every episode thread of the
// run is either waiting in Ask or done, so it holds one request per
// unfinished episode; the tool calls of the answers run on the episodes'
// threads between rounds, as online. The cache decorator sits in front
// (vlm/cached_policy.h): a cache hit never reaches a batch, and the
// request bodies and keys are online mode's.
//
// Nothing is paid twice. Each batch is written to the run store (its
// intent: round, custom ids) before it is created, with a metadata tag;
// then its id. A run killed meanwhile polls that batch when it starts
// again (Attach), or finds it by its tag when only the intent was written,
// and hands its answers to the requests that ask for them. A batch that
// expired or was cancelled gives what it completed; only the rest goes
// into the next round.
//
// A line's answer goes through online mode's checks: a 200 is validated
// (vlm/answer.h); 408/409/429/5xx, a malformed answer and a line the
// batch did not reach go into the next round (the first two count as the
// request's retries, policy.max_retries); a 4xx is the request's error, or
// Refused (every request would get it: the run stops), or
// ResourceExhausted (quota). The provider's trouble (polls that fail for
// outage_wait_s, a batch that fails validation) stops the run without
// charging an episode.
//
// Thread safety: internally locked; one per run process, shared by every
// episode's policy.
#pragma once

#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "store/run_store.h"
#include "vlm/batch_api.h"
#include "vlm/openai_policy.h"
#include "vlm/policy.h"

namespace agnav::vlm {

class BatchRounds {
 public:
  // InvalidArgument when the options are bad or the key variable is unset.
  static Result<std::shared_ptr<BatchRounds>> Open(const OpenAiOptions& options, BatchHooks hooks);
  ~BatchRounds();

  // The run store that records every batch. Batches an earlier start left
  // unfinished are resumed now: polled to their end (waiting for them), and
  // their answers kept for the requests that ask for them again.
  // REQUIRES: before the first Ask; `store` outlives this.
  Status Attach(store::RunStore* store);
  // Marks the batches whose answers were handed out, and lets go of the
  // store. REQUIRES: no Ask under way (every worker has left).
  void Detach();

  // The episode threads taking part: a round starts when all of them that
  // have not left are waiting in Ask.
  void SetWorkers(int n);
  // policy.max_cost_usd: each round is sent only when the budget can
  // reserve all of its requests' estimates; else its requests get
  // OverBudget. REQUIRES: before the first Ask.
  void SetBudget(std::shared_ptr<Budget> budget) { budget_ = std::move(budget); }
  void Leave();  // one of them asks nothing more

  // The answer to `body` (cache key `key`, `where` names episode, step and
  // turn): from a resumed batch at once, or at the end of the next round
  // that completes it.
  Result<PolicyReply> Ask(const std::string& key, const Json& body, const std::string& where);

  struct Stats {
    int rounds = 0;        // rounds this process ran
    int64_t requests = 0;  // request lines it sent
    int64_t resumed = 0;   // answers taken from batches of an earlier start
    double wait_s = 0;     // summed over its rounds
  };
  Stats stats() const;

 private:
  struct Pending;
  struct Part;
  BatchRounds(const OpenAiOptions& options, std::string key, BatchHooks hooks);
  void Loop();
  void RunRound(std::vector<std::shared_ptr<Pending>> round);
  Status Submit(Part* part);
  Status Poll(std::vector<Part*> parts);
  Status Collect(Part* part, std::map<std::string, BatchLineResult>* lines);
  void Deliver(Pending* p, const BatchLineResult* line, const Part& part);
  Status Record(Part* part);
  // policy.max_cost_usd: reserves what the round's `requests` could cost
  // (*estimated: their prompt tokens by key; *reserved: the sum), or
  // OverBudget; then what their answers cost is paid.
  Status ReserveRound(const std::vector<std::pair<std::string, Json>>& requests,
                      std::map<std::string, double>* estimated, double* reserved);
  void SettleRound(const std::map<std::string, std::vector<Pending*>>& by_key,
                   const std::map<std::string, double>& estimated, double reserved);
  void MarkConsumed();

  OpenAiOptions o_;
  BatchApi api_;
  BatchLimits limits_;
  const std::string intent_;  // this process's tag of its batches' intents (random)
  store::RunStore* store_ = nullptr;
  mutable std::mutex mu_;
  std::condition_variable work_cv_;      // a request arrived, or a worker left
  std::condition_variable answered_cv_;  // a round ended
  std::deque<std::shared_ptr<Pending>> pending_;
  std::map<std::string, PolicyReply> ready_;  // resumed batches' answers, by key
  int active_ = 0;                            // worker threads that have not left
  int waiting_ = 0;                           // of them, in Ask
  int round_ = 0;                             // the last round's number (the store's)
  bool closing_ = false;
  Stats stats_;
  std::shared_ptr<Budget> budget_;  // null: no limit
  std::thread thread_;
};

// The inner policy of batch mode: each Respond asks `rounds`.
std::unique_ptr<Policy> NewBatchPolicy(const OpenAiOptions& options,
                                       std::shared_ptr<BatchRounds> rounds);

}  // namespace agnav::vlm
