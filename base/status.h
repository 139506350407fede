// Status and Result<T>: how errors cross module boundaries in agnav.
//
// A Status is either OK or carries a code and a message. Messages name what
// was wrong and where (file, scene id, episode id, JSON pointer), because they
// end up in front of a user: "episodes.json.gz: episode 42: start_rotation is
// not a unit quaternion (norm 1.3)". Library exceptions are caught where the
// library is called and turned into a Status; bugs are CHECKs.
//
// Thread safety: values; copy freely.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace agnav {

class [[nodiscard]] Status {
 public:
  enum class Code {
    kOk = 0,
    kInvalidArgument,  // bad input: a file, a flag, a config key
    kNotFound,
    kCorruption,  // a stored file fails its checks
    kIoError,
    kUnsupported,  // a version or feature we do not read
    kAlreadyExists,
    kInternal,
    // Networks and jobs (values appended; never renumber).
    kUnavailable,       // a server or file is temporarily unusable (5xx, SQLITE_BUSY): retry later
    kRateLimited,       // the server said "slow down" (HTTP 429 without a quota error): retry later
    kDeadlineExceeded,  // a timeout expired before the operation finished
    kCancelled,         // stopped on request (SIGTERM, SIGUSR1, an interrupt)
    kResourceExhausted,  // a quota or a disk is used up (429 insufficient_quota, SQLITE_FULL): do
                         // not retry
    kRefused,      // a server refuses every request as configured (401/403/404, a 400 naming a
                   // parameter): fix the config or the key; retrying cannot help
    kDataLoss,     // a store file is damaged (SQLITE_CORRUPT/NOTADB): stop writing to it
    kUnreachable,  // a provider answered only availability failures for longer than the run
                   // waits (policy.outage_wait_s): rerun to resume
    kOverBudget,   // the next request could take the run past its spending limit
                   // (policy.max_cost_usd): raise it and rerun to resume
  };

  Status() = default;
  static Status Ok() { return Status(); }
  static Status InvalidArgument(std::string msg) {
    return Status(Code::kInvalidArgument, std::move(msg));
  }
  static Status NotFound(std::string msg) { return Status(Code::kNotFound, std::move(msg)); }
  static Status Corruption(std::string msg) { return Status(Code::kCorruption, std::move(msg)); }
  static Status IoError(std::string msg) { return Status(Code::kIoError, std::move(msg)); }
  static Status Unsupported(std::string msg) { return Status(Code::kUnsupported, std::move(msg)); }
  static Status AlreadyExists(std::string msg) {
    return Status(Code::kAlreadyExists, std::move(msg));
  }
  static Status Internal(std::string msg) { return Status(Code::kInternal, std::move(msg)); }
  static Status Unavailable(std::string msg) { return Status(Code::kUnavailable, std::move(msg)); }
  static Status RateLimited(std::string msg) { return Status(Code::kRateLimited, std::move(msg)); }
  static Status DeadlineExceeded(std::string msg) {
    return Status(Code::kDeadlineExceeded, std::move(msg));
  }
  static Status Cancelled(std::string msg) { return Status(Code::kCancelled, std::move(msg)); }
  static Status ResourceExhausted(std::string msg) {
    return Status(Code::kResourceExhausted, std::move(msg));
  }
  static Status Refused(std::string msg) { return Status(Code::kRefused, std::move(msg)); }
  static Status DataLoss(std::string msg) { return Status(Code::kDataLoss, std::move(msg)); }
  static Status Unreachable(std::string msg) { return Status(Code::kUnreachable, std::move(msg)); }
  static Status OverBudget(std::string msg) { return Status(Code::kOverBudget, std::move(msg)); }
  static Status FromCode(Code code, std::string msg) {
    return code == Code::kOk ? Status() : Status(code, std::move(msg));
  }

  bool ok() const { return code_ == Code::kOk; }
  // Worth retrying the same operation later (unavailable, rate limited, deadline exceeded).
  bool IsTransient() const {
    return code_ == Code::kUnavailable || code_ == Code::kRateLimited ||
           code_ == Code::kDeadlineExceeded;
  }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }

  // "corruption: scene.agscene: section 'positions': checksum mismatch".
  std::string ToString() const;
  static const char* CodeName(Code code);

  // Returns a copy whose message is "<context>: <message>" (no-op when OK).
  Status WithContext(const std::string& context) const;

 private:
  Status(Code code, std::string msg) : code_(code), message_(std::move(msg)) {}
  Code code_ = Code::kOk;
  std::string message_;
};

// Either a value or a non-OK Status.
namespace internal {
// Prints "<what>: <status>" and aborts: Result::value() on an error is a bug.
[[noreturn]] void DieOnBadResult(const Status& status);
}  // namespace internal

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}        // NOLINT: implicit by design
  Result(Status status) : v_(std::move(status)) {  // NOLINT
    if (std::get<Status>(v_).ok()) internal::DieOnBadResult(std::get<Status>(v_));
  }

  bool ok() const { return std::holds_alternative<T>(v_); }
  const Status& status() const {
    static const Status kOk;
    return ok() ? kOk : std::get<Status>(v_);
  }
  // REQUIRES: ok(). On an error this is a CHECK failure that prints the status.
  T& value() & {
    Check();
    return std::get<T>(v_);
  }
  const T& value() const& {
    Check();
    return std::get<T>(v_);
  }
  T&& value() && {
    Check();
    return std::get<T>(std::move(v_));
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }

 private:
  void Check() const {
    if (!ok()) internal::DieOnBadResult(std::get<Status>(v_));
  }
  std::variant<T, Status> v_;
};

}  // namespace agnav

#define AGNAV_CONCAT_INNER(a, b) a##b
#define AGNAV_CONCAT(a, b) AGNAV_CONCAT_INNER(a, b)

// Returns from the enclosing function if `expr` (a Status) is not OK.
#define RETURN_IF_ERROR(expr)                      \
  do {                                             \
    ::agnav::Status agnav_status_ = (expr);        \
    if (!agnav_status_.ok()) return agnav_status_; \
  } while (0)

// `ASSIGN_OR_RETURN(auto x, MakeX());` declares x from a Result or returns its Status.
#define ASSIGN_OR_RETURN(lhs, expr) \
  ASSIGN_OR_RETURN_IMPL(AGNAV_CONCAT(agnav_result_, __LINE__), lhs, expr)
#define ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                          \
  if (!tmp.ok()) return tmp.status();         \
  lhs = std::move(tmp).value()

// CHECK: for bugs, never for bad input.
#define CHECK(cond)                                                                 \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      std::fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                 \
    }                                                                               \
  } while (0)
