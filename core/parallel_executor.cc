#include "core/parallel_executor.h"

#include <algorithm>
#include <atomic>
#include <numeric>

namespace fr {

void ParallelExecutor::ForEachLargestFirst(const std::vector<std::size_t>& sizes,
                                           const ItemFn& fn) {
  const std::size_t n = sizes.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return sizes[a] > sizes[b]; });
  std::atomic<std::size_t> next{0};
  Run(workers(), [&](std::size_t worker, std::size_t, std::size_t) {
    for (std::size_t k = next++; k < n; k = next++) fn(worker, order[k]);
  });
}

void ParallelExecutor::RunChunks(std::size_t n, std::size_t chunks, const ChunkFn& fn) {
  if (chunks == 0 || n == 0) return;
  chunks = std::min(chunks, n);
  std::atomic<std::size_t> next{0};
  Run(std::min(workers(), chunks), [&](std::size_t, std::size_t, std::size_t) {
    for (std::size_t c = next++; c < chunks; c = next++)
      fn(c, n * c / chunks, n * (c + 1) / chunks);
  });
}

ParallelExecutor::ParallelExecutor(std::size_t workers) {
  if (workers == 0) workers = std::max(1u, std::thread::hardware_concurrency());
  for (std::size_t w = 1; w < workers; ++w) threads_.emplace_back([this, w] { WorkerLoop(w); });
}

ParallelExecutor::~ParallelExecutor() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  start_cv_.notify_all();
  for (auto& t : threads_) t.join();
}

void ParallelExecutor::Run(std::size_t n, const ChunkFn& fn) {
  const std::size_t k = workers();
  if (k == 1 || n < 2) {
    fn(0, 0, n);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job_ = &fn;
    job_n_ = n;
    pending_ = threads_.size();
    ++generation_;
  }
  start_cv_.notify_all();
  fn(0, 0, n / k);
  std::unique_lock<std::mutex> lock(mutex_);
  done_cv_.wait(lock, [this] { return pending_ == 0; });
  job_ = nullptr;
}

void ParallelExecutor::WorkerLoop(std::size_t worker) {
  std::size_t seen = 0;
  while (true) {
    const ChunkFn* job;
    std::size_t n;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_cv_.wait(lock, [&] { return stopping_ || generation_ != seen; });
      if (stopping_) return;
      seen = generation_;
      job = job_;
      n = job_n_;
    }
    const std::size_t k = workers();
    (*job)(worker, n * worker / k, n * (worker + 1) / k);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      --pending_;
    }
    done_cv_.notify_one();
  }
}

}  // namespace fr
