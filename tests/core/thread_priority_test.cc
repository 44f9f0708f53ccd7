#include "core/thread_priority.h"

#include <thread>

#include <gtest/gtest.h>

namespace fr {
namespace {

TEST(ThreadPriorityTest, LowersOnlyTheCallingThread) {
  const int before = ThisThreadsNice();
  if (before > 12) GTEST_SKIP() << "this process already runs at nice " << before;
  int in_thread = -100;
  Status status;
  std::thread worker([&] {
    status = LowerThisThreadsPriority(before + 7);
    in_thread = ThisThreadsNice();
  });
  worker.join();
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_EQ(in_thread, before + 7);
  EXPECT_EQ(ThisThreadsNice(), before);  // the caller is untouched
}

TEST(ThreadPriorityTest, RejectsValuesOutsideTheNiceRange) {
  EXPECT_FALSE(LowerThisThreadsPriority(-1).ok());
  EXPECT_FALSE(LowerThisThreadsPriority(20).ok());
}

}  // namespace
}  // namespace fr
