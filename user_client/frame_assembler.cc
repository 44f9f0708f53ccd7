#include "user_client/frame_assembler.h"

#include <algorithm>

#include "core/clock.h"

namespace fr {

void FrameAssembler::Add(proto::RegionChunk chunk, std::int64_t now_us) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (chunk.frame_id <= last_emitted_) {
      ++stats_.late_chunks;
      return;
    }
    AssembledFrame& f = pending_[chunk.frame_id];
    if (f.chunks.empty()) {
      f.frame_id = chunk.frame_id;
      f.region_count = chunk.region_count;
      f.first_rx_us = now_us;
    }
    f.last_rx_us = now_us;
    const bool duplicate = std::any_of(f.chunks.begin(), f.chunks.end(), [&](const auto& c) {
      return c.region_index == chunk.region_index;
    });
    if (duplicate || chunk.region_count != f.region_count) {
      ++stats_.late_chunks;
      return;
    }
    f.chunks.push_back(std::move(chunk));
    f.complete = f.chunks.size() == f.region_count;
  }
  cv_.notify_all();
}

std::optional<AssembledFrame> FrameAssembler::PopLocked(std::int64_t now_us) {
  // The newest complete frame wins; otherwise the oldest frame past its deadline.
  auto ready = pending_.end();
  for (auto it = pending_.begin(); it != pending_.end(); ++it) {
    if (it->second.complete) ready = it;
  }
  if (ready == pending_.end()) {
    auto oldest = pending_.begin();
    if (oldest != pending_.end() && now_us - oldest->second.first_rx_us >= deadline_us_) {
      ready = oldest;
    }
  }
  if (ready == pending_.end()) return std::nullopt;
  AssembledFrame out = std::move(ready->second);
  // Older frames are superseded. Every id between the last frame handed on and this one is a
  // dropped frame: superseded here, replaced on the server, or skipped by its pipeline.
  pending_.erase(pending_.begin(), ready);
  pending_.erase(ready);
  if (last_emitted_ > 0) stats_.frames_dropped += out.frame_id - last_emitted_ - 1;
  last_emitted_ = out.frame_id;
  std::sort(out.chunks.begin(), out.chunks.end(),
            [](const auto& a, const auto& b) { return a.region_index < b.region_index; });
  if (out.complete) {
    ++stats_.frames_complete;
  } else {
    ++stats_.frames_partial;
  }
  return out;
}

std::optional<AssembledFrame> FrameAssembler::Pop(std::int64_t now_us) {
  std::lock_guard<std::mutex> lock(mutex_);
  return PopLocked(now_us);
}

std::optional<AssembledFrame> FrameAssembler::WaitPop(double timeout_ms) {
  const std::int64_t deadline = SteadyNowMicros() + static_cast<std::int64_t>(timeout_ms * 1000);
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    const std::int64_t now = SteadyNowMicros();
    if (auto f = PopLocked(now)) return f;
    if (interrupted_ || now >= deadline) return std::nullopt;
    std::int64_t wake = deadline;
    if (!pending_.empty()) {
      wake = std::min<std::int64_t>(
          wake, pending_.begin()->second.first_rx_us + static_cast<std::int64_t>(deadline_us_));
    }
    cv_.wait_for(lock, std::chrono::microseconds(std::max<std::int64_t>(wake - now, 100)));
  }
}

void FrameAssembler::Interrupt() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    interrupted_ = true;
  }
  cv_.notify_all();
}

AssemblerStats FrameAssembler::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace fr
