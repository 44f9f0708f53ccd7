#include "core/status.h"

#include <gtest/gtest.h>

namespace fr {
namespace {

StatusOr<int> Half(int x) {
  if (x % 2 != 0) return InvalidArgumentError("x must be even, got " + std::to_string(x));
  return x / 2;
}

StatusOr<int> Quarter(int x) {
  FR_ASSIGN_OR_RETURN(const int h, Half(x));
  FR_ASSIGN_OR_RETURN(const int q, Half(h));
  return q;
}

TEST(StatusTest, OkAndError) {
  EXPECT_TRUE(Status::Ok().ok());
  const Status s = MalformedError("bad magic");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kMalformed);
  EXPECT_EQ(s.ToString(), "MALFORMED: bad magic");
  EXPECT_EQ(s.WithContext("file.klg").message(), "file.klg: bad magic");
}

TEST(StatusTest, AssignOrReturnPropagates) {
  EXPECT_EQ(*Quarter(8), 2);
  const auto r = Quarter(6);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(), "x must be even, got 3");
}

TEST(StatusTest, StatusOrFromOkStatusIsAnError) {
  const StatusOr<int> r{Status::Ok()};
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInternal);
}

}  // namespace
}  // namespace fr
