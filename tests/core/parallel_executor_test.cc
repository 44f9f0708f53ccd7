// ParallelExecutor: every index is covered exactly once, and RunChunks' split depends on the
// chunk count only — what makes per-chunk partial sums the same on every machine.
#include "core/parallel_executor.h"

#include <atomic>
#include <vector>

#include <gtest/gtest.h>

namespace fr {
namespace {

TEST(ParallelExecutorTest, RunChunksCoversEveryIndexOnceWithTheSameSplitForAnyWorkerCount) {
  constexpr std::size_t kN = 1000, kChunks = 16;
  std::vector<std::pair<std::size_t, std::size_t>> reference;
  for (std::size_t workers : {1u, 2u, 3u, 5u}) {
    ParallelExecutor pool(workers);
    std::vector<std::atomic<int>> hits(kN);
    std::vector<std::pair<std::size_t, std::size_t>> ranges(kChunks, {0, 0});
    std::atomic<int> calls{0};
    pool.RunChunks(kN, kChunks, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
      ASSERT_LT(chunk, kChunks);
      ranges[chunk] = {begin, end};
      for (std::size_t i = begin; i < end; ++i) ++hits[i];
      ++calls;
    });
    EXPECT_EQ(calls.load(), static_cast<int>(kChunks)) << workers << " workers";
    for (std::size_t i = 0; i < kN; ++i) ASSERT_EQ(hits[i].load(), 1) << "index " << i;
    if (reference.empty()) reference = ranges;
    EXPECT_EQ(ranges, reference) << workers << " workers";
  }
}

TEST(ParallelExecutorTest, RunChunksWithFewerItemsThanChunksCallsOncePerItem) {
  ParallelExecutor pool(2);
  std::atomic<int> calls{0}, covered{0};
  pool.RunChunks(3, 16, [&](std::size_t, std::size_t begin, std::size_t end) {
    ++calls;
    covered += static_cast<int>(end - begin);
  });
  EXPECT_EQ(calls.load(), 3);
  EXPECT_EQ(covered.load(), 3);
  pool.RunChunks(0, 16, [&](std::size_t, std::size_t, std::size_t) { ++calls; });
  EXPECT_EQ(calls.load(), 3);
}

}  // namespace
}  // namespace fr
