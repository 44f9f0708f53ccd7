// ParallelExecutor: a fixed set of worker threads for splitting one frame's work over the
// machine's cores without creating threads per frame.
//
// Run(n, fn) calls fn(worker, begin, end) on disjoint, contiguous chunks covering [0, n), one
// chunk per worker (worker 0 is the calling thread), and returns when all are done.
// Thread safety: Run may be called from one thread at a time.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace fr {

class ParallelExecutor {
 public:
  // `workers` = total threads including the caller; 0 = std::thread::hardware_concurrency().
  explicit ParallelExecutor(std::size_t workers = 0);
  ~ParallelExecutor();
  ParallelExecutor(const ParallelExecutor&) = delete;
  ParallelExecutor& operator=(const ParallelExecutor&) = delete;

  std::size_t workers() const { return threads_.size() + 1; }

  using ChunkFn = std::function<void(std::size_t worker, std::size_t begin, std::size_t end)>;
  void Run(std::size_t n, const ChunkFn& fn);

  // Calls fn(worker, i) once for every i in [0, sizes.size()), items pulled by whichever worker
  // is free, the largest `sizes[i]` first: items that differ 10x in cost (regions of a frame)
  // then finish together.
  using ItemFn = std::function<void(std::size_t worker, std::size_t item)>;
  void ForEachLargestFirst(const std::vector<std::size_t>& sizes, const ItemFn& fn);

  // Splits [0, n) into `chunks` contiguous ranges of (nearly) equal length and calls
  // fn(chunk, begin, end) once per range, ranges pulled by whichever worker is free. The split
  // depends on `chunks` only, never on the number of workers, so per-chunk partial results
  // merged in chunk order are the same on every machine; and rows that cost 10x more than
  // others (the image half with the scene in it) no longer leave a worker idle.
  void RunChunks(std::size_t n, std::size_t chunks, const ChunkFn& fn);

 private:
  void WorkerLoop(std::size_t worker);

  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable start_cv_, done_cv_;
  const ChunkFn* job_ = nullptr;
  std::size_t job_n_ = 0;
  std::size_t generation_ = 0;
  std::size_t pending_ = 0;
  bool stopping_ = false;
};

}  // namespace fr
