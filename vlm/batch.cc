#include "vlm/batch.h"

#include <algorithm>
#include <cstdio>
#include <optional>
#include <random>

#include "base/clock.h"
#include "base/json.h"
#include "base/log.h"
#include "base/redact.h"
#include "vlm/answer.h"
#include "vlm/cached_policy.h"
#include "vlm/openai_errors.h"
#include "vlm/tokens.h"

namespace agnav::vlm {

struct BatchRounds::Pending {
  std::string key, where;
  Json body;
  int tries = 0;          // rounds that gave it an unusable answer (policy.max_retries)
  bool answered = false;  // set by the rounds' thread (result final)...
  bool done = false;      // ... and then, under mu_, for Ask to see
  Result<PolicyReply> result = Status::Internal("unanswered");
};

struct BatchRounds::Part {
  store::BatchRecord rec;
  BatchInfo info;
  std::vector<BatchLine> lines;
  Stopwatch since;         // since it was created (or resumed)
  double wait_before = 0;  // its wait before this start
};

namespace {

bool TerminalState(const std::string& state) {
  BatchInfo b;
  b.status = state;
  return b.Terminal() || state == "abandoned";
}

std::string RandomHex() {
  std::mt19937_64 rng(std::random_device{}());
  char buf[24];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(rng()));
  return buf;
}

// The reply to a 200 line, or why it is not one.
Result<PolicyReply> LineReply(const OpenAiOptions& o, const std::string& body) {
  ASSIGN_OR_RETURN(Answer answer, ParseChatCompletion(body));
  RedactStrings(&answer.message);  // a key the raw bytes hid behind JSON escapes
  return ReplyOfAnswer(o, std::move(answer), /*batch=*/true);
}

}  // namespace

BatchRounds::BatchRounds(const OpenAiOptions& o, std::string key, BatchHooks hooks)
    : o_(o), api_(o, std::move(key), hooks), limits_(hooks.limits), intent_(RandomHex()) {}

Result<std::shared_ptr<BatchRounds>> BatchRounds::Open(const OpenAiOptions& options,
                                                       BatchHooks hooks) {
  RETURN_IF_ERROR(options.Validate());
  ASSIGN_OR_RETURN(std::string key, ReadApiKey(options));
  std::shared_ptr<BatchRounds> r(new BatchRounds(options, std::move(key), std::move(hooks)));
  r->thread_ = std::thread([p = r.get()] { p->Loop(); });
  return r;
}

BatchRounds::~BatchRounds() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    closing_ = true;
  }
  work_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void BatchRounds::SetWorkers(int n) {
  std::lock_guard<std::mutex> lock(mu_);
  active_ = n;
}

void BatchRounds::Leave() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    --active_;
  }
  work_cv_.notify_all();
}

BatchRounds::Stats BatchRounds::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stats_;
}

Result<PolicyReply> BatchRounds::Ask(const std::string& key, const Json& body,
                                     const std::string& where) {
  std::unique_lock<std::mutex> lock(mu_);
  if (auto it = ready_.find(key); it != ready_.end()) {
    PolicyReply r = std::move(it->second);
    ready_.erase(it);
    // Paid by an earlier start's batch: on the ledger now.
    if (budget_) budget_->Settle(0, r.usage.value("cost_usd", 0.0));
    return r;
  }
  auto p = std::make_shared<Pending>();
  p->key = key;
  p->body = body;
  p->where = where;
  pending_.push_back(p);
  ++waiting_;
  work_cv_.notify_all();
  answered_cv_.wait(lock, [&] { return p->done; });
  return std::move(p->result);
}

void BatchRounds::Loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    work_cv_.wait(lock, [this] { return closing_ || (!pending_.empty() && waiting_ >= active_); });
    if (closing_ && pending_.empty()) break;
    std::vector<std::shared_ptr<Pending>> round(pending_.begin(), pending_.end());
    const bool closing = closing_;
    lock.unlock();
    if (closing) {
      for (auto& p : round) {
        p->result = Status::Cancelled(p->where + ": the run is ending; the request was not sent");
        p->answered = true;
      }
    } else {
      RunRound(round);
    }
    lock.lock();
    const auto before = pending_.size();
    for (auto& p : round) p->done = p->answered;
    pending_.erase(std::remove_if(pending_.begin(), pending_.end(),
                                  [](const std::shared_ptr<Pending>& p) { return p->done; }),
                   pending_.end());
    waiting_ -= static_cast<int>(before - pending_.size());
    answered_cv_.notify_all();
  }
  lock.unlock();
  MarkConsumed();
}

void BatchRounds::RunRound(std::vector<std::shared_ptr<Pending>> round) {
  auto fail = [](const std::vector<Pending*>& ps, const Status& s) {
    for (Pending* p : ps) {
      p->result = s.code() == Status::Code::kCancelled ? s.WithContext(p->where) : s;
      p->answered = true;
    }
  };
  std::vector<Pending*> all;
  for (auto& p : round) all.push_back(p.get());
  if (api_.Cancelled()) {
    fail(all, Status::Cancelled("stopping (signal): the round's requests were not sent"));
    return;
  }
  MarkConsumed();  // every answer handed out so far is in the cache: the episodes asked again
  std::map<std::string, std::vector<Pending*>> by_key;  // one line per distinct request
  std::vector<std::pair<std::string, Json>> requests;
  for (Pending* p : all) {
    auto& same = by_key[p->key];
    if (same.empty()) requests.emplace_back(p->key, p->body);
    same.push_back(p);
  }
  auto files = SplitBatchInput(requests, limits_);
  if (!files.ok()) return fail(all, files.status());
  // policy.max_cost_usd: the round is sent only when all of it could be paid.
  std::map<std::string, double> estimated;  // prompt tokens, by key
  double reserved = 0;
  if (Status b = ReserveRound(requests, &estimated, &reserved); !b.ok()) return fail(all, b);
  // A round that fails before its answers gives its reservation back (a
  // batch that was created and is resumed later is paid as it is handed out).
  auto fail_round = [&](const Status& s) {
    if (budget_) budget_->Settle(reserved, 0);
    fail(all, s);
  };
  Stopwatch wait;
  std::vector<Part> parts(files->size());
  std::vector<Part*> polled;
  ++round_;
  for (size_t i = 0; i < parts.size(); ++i) {
    parts[i].rec.round = round_;
    parts[i].rec.part = static_cast<int>(i);
    parts[i].lines = std::move((*files)[i]);
    if (Status s = Submit(&parts[i]); !s.ok()) return fail_round(s);
    polled.push_back(&parts[i]);
  }
  if (Status s = Poll(polled); !s.ok()) return fail_round(s);
  for (Part& part : parts) {
    std::map<std::string, BatchLineResult> lines;
    Status collected = Collect(&part, &lines);
    for (const BatchLine& line : part.lines) {
      if (!collected.ok()) {
        fail(by_key[line.custom_id], collected);
        continue;
      }
      auto it = lines.find(line.custom_id);
      for (Pending* p : by_key[line.custom_id]) {
        Deliver(p, it == lines.end() ? nullptr : &it->second, part);
      }
    }
  }
  SettleRound(by_key, estimated, reserved);
  std::lock_guard<std::mutex> lock(mu_);
  ++stats_.rounds;
  stats_.requests += static_cast<int64_t>(requests.size());
  stats_.wait_s += wait.Seconds();
  log::Info("batch round {}: {} requests in {} batch{}, {:.1f} s", round_, requests.size(),
            parts.size(), parts.size() == 1 ? "" : "es", wait.Seconds());
}

Status BatchRounds::ReserveRound(const std::vector<std::pair<std::string, Json>>& requests,
                                 std::map<std::string, double>* estimated, double* reserved) {
  if (!budget_) return Status::Ok();
  for (const auto& [key, body] : requests) {
    const double tokens = EstimateRequestTokens(body, body.dump().size(), 0);
    (*estimated)[key] = tokens;
    *reserved += budget_->Estimate(o_.price, tokens, o_.max_tokens, o_.price.batch_discount);
  }
  return budget_->Reserve(*reserved);
}

void BatchRounds::SettleRound(const std::map<std::string, std::vector<Pending*>>& by_key,
                              const std::map<std::string, double>& estimated, double reserved) {
  if (!budget_) return;
  double paid = 0;
  for (const auto& [key, prompt] : estimated) {
    auto it = by_key.find(key);
    if (it == by_key.end() || it->second.empty()) continue;
    const Pending* p = it->second.front();
    if (!p->answered || !p->result.ok()) continue;
    const Json& usage = p->result->usage;
    paid += usage.value("cost_usd", 0.0);
    budget_->SeeAnswer(prompt, usage.value("prompt_tokens", 0.0),
                       usage.value("completion_tokens", 0.0));
  }
  budget_->Settle(reserved, paid);
}

Status BatchRounds::Record(Part* part) {
  if (store_ == nullptr || part->rec.seq == 0) return Status::Ok();
  Status s = store_->UpdateBatch(part->rec);
  if (s.ok()) return s;
  return Status::DataLoss(store_->path() + ": cannot record batch " + part->rec.intent + " (" +
                          part->rec.batch_id + "): " + s.message());
}

Status BatchRounds::Submit(Part* part) {
  store::BatchRecord& rec = part->rec;
  char tag[64];
  std::snprintf(tag, sizeof(tag), "agnav-%s-r%d-p%d", intent_.c_str(), rec.round, rec.part);
  rec.intent = tag;
  rec.state = "intent";
  rec.created_at = UtcNowIso8601();
  std::string jsonl;
  for (const BatchLine& line : part->lines) {
    rec.custom_ids.push_back(line.custom_id);
    jsonl += line.text;
    jsonl += '\n';
  }
  // The intent first: a kill after the batch exists finds it by its tag.
  if (store_ != nullptr) {
    auto seq = store_->AddBatch(rec);
    if (!seq.ok()) {
      return Status::DataLoss(
          store_->path() + ": cannot record a batch before creating it: " + seq.status().message());
    }
    rec.seq = *seq;
  }
  ASSIGN_OR_RETURN(std::string file_id, api_.Upload(jsonl, "agnav-" + std::string(tag) + ".jsonl"));
  ASSIGN_OR_RETURN(part->info, api_.Create(file_id, rec.intent));
  part->since.Reset();
  rec.batch_id = part->info.id;
  rec.state = part->info.status;
  rec.request_counts = part->info.request_counts;
  return Record(part);
}

Status BatchRounds::Poll(std::vector<Part*> parts) {
  double delay = o_.batch_poll_initial_s;
  while (true) {
    bool all = true;
    std::string ids;
    for (Part* p : parts) {
      if (p->info.Terminal()) continue;
      ASSIGN_OR_RETURN(BatchInfo b, api_.Get(p->rec.batch_id));
      p->info = std::move(b);
      p->rec.state = p->info.status;
      p->rec.request_counts = p->info.request_counts;
      p->rec.output_file_id = p->info.output_file_id;
      p->rec.error_file_id = p->info.error_file_id;
      p->rec.wait_s = p->wait_before + p->since.Seconds();
      RETURN_IF_ERROR(Record(p));  // agnav status shows the state and the wait
      if (!p->info.Terminal()) {
        all = false;
        ids += (ids.empty() ? "" : ", ") + p->rec.batch_id;
      }
    }
    if (all) return Status::Ok();
    if (!api_.Sleep(delay)) {
      return Status::Cancelled("stopping (signal) while batch " + ids +
                               " is in flight; the next start polls it (nothing is sent again)");
    }
    delay = std::min(o_.batch_poll_max_s, delay * 1.5);
  }
}

Status BatchRounds::Collect(Part* part, std::map<std::string, BatchLineResult>* lines) {
  const std::string& id = part->rec.batch_id;
  if (part->info.status == "failed") {
    part->rec.consumed = true;  // nothing to resume
    RETURN_IF_ERROR(Record(part));
    return Status::Refused("batch " + id + " failed: " +
                           (part->info.errors.empty() ? "(no errors given)" : part->info.errors) +
                           " -- every request of this config would be refused the same way: "
                           "fix it and rerun (finished steps are kept)");
  }
  // A line is at most max_response_mb, a file at most 2 GiB.
  const size_t per_line = static_cast<size_t>(o_.max_response_mb * (1 << 20));
  const size_t cap = std::min(size_t{2} << 30, (part->rec.custom_ids.size() + 1) * per_line);
  int skipped = 0;
  for (const std::string* file : {&part->info.output_file_id, &part->info.error_file_id}) {
    if (file->empty()) continue;
    ASSIGN_OR_RETURN(std::string text, api_.Download(*file, cap));
    ParseBatchResults(text, lines, &skipped);
  }
  if (skipped > 0) {
    log::Warn("batch {}: {} lines of its files are not result lines (skipped)", id, skipped);
  }
  return Status::Ok();
}

void BatchRounds::Deliver(Pending* p, const BatchLineResult* line, const Part& part) {
  const std::string& id = part.rec.batch_id;
  auto retry = [&](const std::string& why, bool counts) {
    if (!counts || ++p->tries <= o_.max_retries) {
      log::Warn("{}: {}; it goes into the next round", p->where, why);
      return;
    }
    p->result = Status::InvalidArgument(p->where + ": " + why + "; gave up after " +
                                        std::to_string(p->tries) + " batch rounds");
    p->answered = true;
  };
  const bool unfinished = part.info.status == "expired" || part.info.status == "cancelled";
  if (line == nullptr || (line->status_code == 0 && (line->error_code == "batch_expired" ||
                                                     line->error_code == "batch_cancelled"))) {
    // Not this request's failure: the batch ended before it (or lost it).
    retry("batch " + id + " (" + part.info.status + ") did not answer it", !unfinished);
    return;
  }
  const std::string code = std::to_string(line->status_code);
  if (line->status_code == 200) {
    auto reply = LineReply(o_, line->body);
    if (reply.ok()) {
      reply->latency_s = part.rec.wait_s;
      reply->attempts = p->tries + 1;
      p->result = std::move(reply);
      p->answered = true;
      return;
    }
    retry("batch " + id + " answered 200 with a malformed answer: " + reply.status().message(),
          true);
    return;
  }
  if (line->status_code == 0 || RetryableStatus(line->status_code)) {
    retry("batch " + id + ": " +
              (line->status_code ? "HTTP " + code + ": " + Excerpt(line->body, 200)
                                 : line->error_code + ": " + line->error_message),
          true);
    return;
  }
  const ClientError ce = ClassifyClientError(line->status_code, line->body);
  const std::string what =
      Redact(p->where + ": HTTP " + code + " in batch " + id +
             (ce.detail.empty() ? "" : " " + ce.detail) + ": " + Excerpt(line->body, 300));
  if (ce.quota) {
    p->result = Status::ResourceExhausted(what + " -- " + ce.fix);
  } else if (ce.dooms_run) {
    p->result = Status::Refused(what + " -- every request of this config would be refused: fix " +
                                ce.config_key + " and rerun (finished steps are kept)");
  } else {
    p->result = Status::InvalidArgument(what);
  }
  p->answered = true;
}

void BatchRounds::MarkConsumed() {
  if (store_ == nullptr) return;
  auto rows = store_->Batches();
  if (!rows.ok()) {
    log::Warn("{}: {}", store_->path(), rows.status().message());
    return;
  }
  for (store::BatchRecord& r : *rows) {
    if (r.consumed || !TerminalState(r.state)) continue;
    r.consumed = true;
    if (Status s = store_->UpdateBatch(r); !s.ok())
      log::Warn("{}: {}", store_->path(), s.message());
  }
}

void BatchRounds::Detach() {
  MarkConsumed();
  store_ = nullptr;
}

Status BatchRounds::Attach(store::RunStore* store) {
  store_ = store;
  ASSIGN_OR_RETURN(std::vector<store::BatchRecord> rows, store->Batches());
  for (const auto& r : rows) round_ = std::max(round_, r.round);
  for (const auto& r : rows) {
    if (r.consumed) continue;
    Part part;
    part.rec = r;
    part.wait_before = r.wait_s;
    if (r.batch_id.empty()) {
      ASSIGN_OR_RETURN(std::optional<BatchInfo> found, api_.FindByIntent(r.intent));
      if (!found) {
        log::Info("{}: batch {} was never created; its requests are asked again", store->path(),
                  r.intent);
        part.rec.state = "abandoned";
        part.rec.consumed = true;
        RETURN_IF_ERROR(Record(&part));
        continue;
      }
      part.rec.batch_id = found->id;
    }
    log::Info(
        "{}: batch {} of round {} ({} requests, from an earlier start) is polled, not sent "
        "again",
        store->path(), part.rec.batch_id, r.round, r.custom_ids.size());
    RETURN_IF_ERROR(Poll({&part}));
    std::map<std::string, BatchLineResult> lines;
    Status collected = Collect(&part, &lines);
    if (collected.code() == Status::Code::kRefused && part.info.status == "failed") {
      log::Warn("{}; its requests are asked again", collected.message());
      continue;
    }
    RETURN_IF_ERROR(collected);
    for (const auto& [key, line] : lines) {
      if (line.status_code != 200) continue;  // asked again in a round
      auto reply = LineReply(o_, line.body);
      if (!reply.ok()) continue;
      reply->latency_s = part.rec.wait_s;
      std::lock_guard<std::mutex> lock(mu_);
      ready_[key] = std::move(*reply);
      ++stats_.resumed;
    }
  }
  return Status::Ok();
}

namespace {

class BatchPolicy : public Policy {
 public:
  BatchPolicy(OpenAiOptions o, std::shared_ptr<BatchRounds> rounds)
      : o_(std::move(o)), rounds_(std::move(rounds)) {}
  std::string name() const override { return "openai"; }

  Result<PolicyReply> Respond(const ChatRequest& request, const AskedAt& at) override {
    // The cache's key names the request in the batch (custom_id).
    ASSIGN_OR_RETURN(CacheEnvelope env, MakeCacheEnvelope(o_, request, 0));
    return rounds_->Ask(env.key, ChatCompletionBody(o_, request), at.Describe());
  }

 private:
  OpenAiOptions o_;
  std::shared_ptr<BatchRounds> rounds_;
};

}  // namespace

std::unique_ptr<Policy> NewBatchPolicy(const OpenAiOptions& options,
                                       std::shared_ptr<BatchRounds> rounds) {
  return std::make_unique<BatchPolicy>(options, std::move(rounds));
}

}  // namespace agnav::vlm
