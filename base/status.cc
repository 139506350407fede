#include "base/status.h"

#include <cstdio>
#include <cstdlib>

namespace agnav {

const char* Status::CodeName(Code code) {
  switch (code) {
    case Code::kOk:
      return "ok";
    case Code::kInvalidArgument:
      return "invalid argument";
    case Code::kNotFound:
      return "not found";
    case Code::kCorruption:
      return "corruption";
    case Code::kIoError:
      return "I/O error";
    case Code::kUnsupported:
      return "unsupported";
    case Code::kAlreadyExists:
      return "already exists";
    case Code::kInternal:
      return "internal error";
    case Code::kUnavailable:
      return "unavailable";
    case Code::kRateLimited:
      return "rate limited";
    case Code::kDeadlineExceeded:
      return "deadline exceeded";
    case Code::kUnreachable:
      return "provider unavailable";
    case Code::kCancelled:
      return "cancelled";
    case Code::kResourceExhausted:
      return "resource exhausted";
    case Code::kRefused:
      return "refused";
    case Code::kDataLoss:
      return "damaged store";
    case Code::kOverBudget:
      return "over budget";
  }
  return "unknown";
}

std::string Status::ToString() const {
  if (ok()) return "ok";
  return std::string(CodeName(code_)) + ": " + message_;
}

Status Status::WithContext(const std::string& context) const {
  if (ok()) return *this;
  return Status(code_, context + ": " + message_);
}

namespace internal {

void DieOnBadResult(const Status& status) {
  if (status.ok()) {
    std::fprintf(stderr, "CHECK failed: Result constructed from an OK Status\n");
  } else {
    std::fprintf(stderr, "CHECK failed: Result::value() on an error: %s\n",
                 status.ToString().c_str());
  }
  std::abort();
}

}  // namespace internal

}  // namespace agnav
