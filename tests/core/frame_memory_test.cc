#include "core/frame_memory.h"

#include <sys/resource.h>

#include <cstdint>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

namespace fr {
namespace {

long MinorFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

// Frame-like cycles: four 4 MB buffers allocated, written (zero-filled), freed. Returns the minor
// page faults of cycles 2..n (the first one maps the pages).
long FaultsAfterTheFirstCycle(int cycles) {
  long after_first = 0;
  std::uint64_t sum = 0;
  for (int c = 0; c < cycles; ++c) {
    if (c == 1) after_first = MinorFaults();
    std::vector<std::unique_ptr<std::vector<std::uint8_t>>> buffers;
    for (int b = 0; b < 4; ++b) {
      buffers.push_back(std::make_unique<std::vector<std::uint8_t>>(4u << 20));
      sum += (*buffers.back())[static_cast<std::size_t>(c) * 4096];
    }
  }
  EXPECT_EQ(sum, 0u);
  return MinorFaults() - after_first;
}

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitizedAllocator = true;  // the sanitizer's allocator, not glibc's, serves malloc
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitizedAllocator = true;
#else
constexpr bool kSanitizedAllocator = false;
#endif
#else
constexpr bool kSanitizedAllocator = false;
#endif

TEST(FrameMemoryTest, FreedFrameBuffersAreReusedWithoutFaultingAgain) {
  if (kSanitizedAllocator) GTEST_SKIP() << "a sanitizer replaces glibc's malloc in this build";
  const long pages_per_cycle = (16l << 20) / 4096;
  const long before = FaultsAfterTheFirstCycle(10);
  const Status s = KeepFrameMemoryForReuse();
#if defined(__GLIBC__)
  ASSERT_TRUE(s.ok()) << s.ToString();
  FaultsAfterTheFirstCycle(1);  // the heap grows to the cycle's size once
  const long after = FaultsAfterTheFirstCycle(10);
  std::printf("minor faults in 9 cycles of 16 MB: %ld with glibc's defaults, %ld after\n", before,
              after);
  EXPECT_LT(after, pages_per_cycle / 10);
#else
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  (void)before;
#endif
}

TEST(FrameMemoryTest, NonsensePoliciesAreRefusedByName) {
  EXPECT_TRUE(FrameMemoryPolicy{}.Validate().ok());
  FrameMemoryPolicy p;
  p.mmap_threshold_bytes = 64u << 20;
  EXPECT_NE(p.Validate().message().find("mmap_threshold_bytes"), std::string::npos);
  p = {};
  p.trim_threshold_bytes = 1 << 20;
  EXPECT_NE(p.Validate().message().find("trim_threshold_bytes"), std::string::npos);
}

}  // namespace
}  // namespace fr
