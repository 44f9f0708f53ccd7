#include "core/parallel_executor.h"

namespace fr {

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
