#include "base/status.h"

#include "tests/test_util.h"

namespace agnav {
namespace {

Result<int> Half(int x) {
  if (x % 2) return Status::InvalidArgument(std::to_string(x) + " is odd");
  return x / 2;
}

Result<int> Quarter(int x) {
  ASSIGN_OR_RETURN(int h, Half(x));
  ASSIGN_OR_RETURN(int q, Half(h));
  return q;
}

TEST(StatusTest, CodesAndContext) {
  Status s = Status::Corruption("section 'positions': checksum mismatch").WithContext("a.agscene");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), Status::Code::kCorruption);
  EXPECT_EQ(s.message(), "a.agscene: section 'positions': checksum mismatch");
  EXPECT_EQ(s.ToString(), "corruption: a.agscene: section 'positions': checksum mismatch");
  EXPECT_TRUE(Status::Ok().WithContext("x").ok());
}

TEST(StatusTest, ResultPropagates) {
  ASSERT_TRUE(Quarter(8).ok());
  EXPECT_EQ(*Quarter(8), 2);
  auto bad = Quarter(6);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "3 is odd");
}

TEST(StatusTest, NetworkAndJobCodes) {
  EXPECT_EQ(Status::Unavailable("x").ToString(), "unavailable: x");
  EXPECT_EQ(Status::RateLimited("x").ToString(), "rate limited: x");
  EXPECT_EQ(Status::DeadlineExceeded("x").ToString(), "deadline exceeded: x");
  EXPECT_EQ(Status::Cancelled("x").ToString(), "cancelled: x");
  EXPECT_EQ(Status::ResourceExhausted("x").ToString(), "resource exhausted: x");
  EXPECT_TRUE(Status::Unavailable("").IsTransient());
  EXPECT_TRUE(Status::RateLimited("").IsTransient());
  EXPECT_TRUE(Status::DeadlineExceeded("").IsTransient());
  EXPECT_FALSE(Status::ResourceExhausted("").IsTransient());
  EXPECT_FALSE(Status::Cancelled("").IsTransient());
}

// Regression: value() on an error threw std::bad_variant_access, which said
// nothing about the error.
TEST(StatusDeathTest, ValueOnErrorIsACheckFailureWithTheMessage) {
  EXPECT_DEATH((void)Half(3).value(),
               "Result::value\\(\\) on an error: invalid argument: 3 is odd");
}

}  // namespace
}  // namespace agnav
