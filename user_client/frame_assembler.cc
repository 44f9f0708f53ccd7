#include "user_client/frame_assembler.h"

#include <algorithm>

#include "core/clock.h"

namespace fr {
namespace {

// What a waiting chunk costs: its payload and its own record, so that a server sending many
// empty chunks is bounded too.
std::size_t ChargedBytes(const proto::RegionChunk& c) {
  return c.payload.size() + sizeof(proto::RegionChunk);
}

}  // namespace

Status FrameAssembler::Add(proto::RegionChunk chunk, std::int64_t now_us) {
  bool wake = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (chunk.frame_id <= last_emitted_) {
      ++stats_.late_chunks;
      return Status::Ok();
    }
    if (newest_seen_ > 0 && chunk.frame_id > newest_seen_ &&
        chunk.frame_id - newest_seen_ > limits_.max_frame_id_jump) {
      return MalformedError("RegionChunk: frame id jumped from " + std::to_string(newest_seen_) +
                            " to " + std::to_string(chunk.frame_id) + " (more than " +
                            std::to_string(limits_.max_frame_id_jump) + " frames ahead)");
    }
    newest_seen_ = std::max(newest_seen_, chunk.frame_id);
    const std::size_t bytes = ChargedBytes(chunk);
    if (bytes > limits_.max_pending_bytes) {
      return ResourceExhaustedError("RegionChunk of frame " + std::to_string(chunk.frame_id) +
                                    " holds " + std::to_string(bytes) + " bytes, over the " +
                                    std::to_string(limits_.max_pending_bytes) +
                                    "-byte bound for frames being assembled");
    }
    // Make room: older frames go first; a newer frame than everything waiting displaces the
    // oldest when the frame count is at its bound.
    if (pending_.count(chunk.frame_id) == 0 && pending_.size() >= limits_.max_pending_frames) {
      if (chunk.frame_id < pending_.begin()->first) {
        ++stats_.late_chunks;
        return Status::Ok();
      }
      EvictOldestLocked();
    }
    while (pending_bytes_ + bytes > limits_.max_pending_bytes && !pending_.empty() &&
           pending_.begin()->first != chunk.frame_id) {
      EvictOldestLocked();
    }
    if (pending_bytes_ + bytes > limits_.max_pending_bytes) {
      return ResourceExhaustedError("frame " + std::to_string(chunk.frame_id) + " exceeds the " +
                                    std::to_string(limits_.max_pending_bytes) +
                                    "-byte bound for frames being assembled");
    }
    AssembledFrame& f = pending_[chunk.frame_id];
    wake = f.chunks.empty();  // a new frame: its deadline may be the next one to wait for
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
      return Status::Ok();
    }
    if (f.declared_points + chunk.point_count > limits_.max_frame_points) {
      return ResourceExhaustedError("frame " + std::to_string(chunk.frame_id) + " declares over " +
                                    std::to_string(limits_.max_frame_points) +
                                    " points, more than the client decodes for a frame");
    }
    f.declared_points += chunk.point_count;
    pending_bytes_ += bytes;
    f.map |= chunk.kind != proto::ChunkKind::kRegion;
    f.chunks.push_back(std::move(chunk));
    f.complete = f.chunks.size() == f.region_count;
    wake = wake || f.complete;
  }
  // Only a new or completed frame changes what WaitPop can take or when it must look again; a
  // wake-up per chunk cost two context switches per chunk (a delta frame has hundreds).
  if (wake) cv_.notify_all();
  return Status::Ok();
}

std::int64_t FrameAssembler::DeadlineUs(const AssembledFrame& f) const {
  if (f.map) return f.last_rx_us + static_cast<std::int64_t>(limits_.map_frame_idle_ms * 1000.0);
  return f.first_rx_us + static_cast<std::int64_t>(deadline_us_);
}

void FrameAssembler::EvictOldestLocked() {
  auto oldest = pending_.begin();
  for (const auto& c : oldest->second.chunks) pending_bytes_ -= ChargedBytes(c);
  pending_.erase(oldest);
  ++stats_.evicted_frames;
}

std::size_t FrameAssembler::pending_bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return pending_bytes_;
}

std::optional<AssembledFrame> FrameAssembler::PopLocked(std::int64_t now_us) {
  // The newest complete frame wins; otherwise the oldest frame past its deadline. A map frame
  // ends the search: it is handed on (complete, or partial once its chunks stopped coming) or
  // waited for, after any region frame before it.
  auto ready = pending_.end();
  for (auto it = pending_.begin(); it != pending_.end(); ++it) {
    if (it->second.map) {
      if (ready == pending_.end() && (it->second.complete || now_us >= DeadlineUs(it->second))) {
        ready = it;
      }
      break;
    }
    if (it->second.complete) ready = it;
  }
  if (ready == pending_.end()) {
    auto oldest = pending_.begin();
    if (oldest != pending_.end() && now_us >= DeadlineUs(oldest->second)) ready = oldest;
  }
  if (ready == pending_.end()) return std::nullopt;
  AssembledFrame out = std::move(ready->second);
  // Older frames are superseded. Every id between the last frame handed on and this one is a
  // dropped frame: superseded here, replaced on the server, or skipped by its pipeline.
  for (auto it = pending_.begin(); it != ready; ++it) {
    for (const auto& c : it->second.chunks) pending_bytes_ -= ChargedBytes(c);
  }
  for (const auto& c : out.chunks) pending_bytes_ -= ChargedBytes(c);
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
      wake = std::min(wake, DeadlineUs(pending_.begin()->second));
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
