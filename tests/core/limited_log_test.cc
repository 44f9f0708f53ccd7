#include <gtest/gtest.h>

#include "core/log.h"

namespace fr::log {
namespace {

// A peer can cause some lines at will (issue 37 L3): at most `per_second` of them are written.
TEST(LimitedLogTest, WritesAtMostItsRateAndCountsTheRest) {
  LimitedLog limited(5);
  std::uint64_t suppressed = 99;
  int admitted = 0;
  for (int i = 0; i < 1000; ++i) admitted += limited.Admit(&suppressed) ? 1 : 0;
  // The loop takes far less than a second on any machine; at most two windows if not.
  EXPECT_GE(admitted, 5);
  EXPECT_LE(admitted, 10);
  EXPECT_EQ(limited.suppressed_total(), static_cast<std::uint64_t>(1000 - admitted));
  EXPECT_EQ(suppressed, 0u) << "the first lines of a window follow no suppressed ones";
}

}  // namespace
}  // namespace fr::log
