// FrameAssembler: groups region chunks by frame id and hands frames on in order.
//
// A frame is ready when all of its regions arrived, or when `deadline_ms` passed since its
// first chunk (then with what arrived, flagged partial). A ready frame supersedes every older
// one still waiting (they are dropped), and chunks of frames older than the last one handed on
// are discarded, so an older frame is never rendered after a newer one. Delta map frames are
// the exception: each changes what the client holds, so none is superseded; they are handed on
// in order (a newer frame waits for an older map frame), and one is handed on partial only when
// no chunk of it arrived for `map_frame_idle_ms`: its chunks are sent back to back, and a partial
// one costs a resync of the whole map, so a large frame on a slow link must not be cut at the
// region frames' deadline. Thread-safe: the network thread adds, the render thread pops. No I/O.
//
// The server is not trusted: at most `max_pending_frames` frames wait (the oldest is dropped
// for a newer one), their chunks hold at most `max_pending_bytes` (payload and per-chunk record;
// older frames are dropped to make room; one frame larger than that is an error), and a frame id
// more than `max_frame_id_jump` past the newest seen is an error — such a chunk would otherwise
// make every later frame look old.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <vector>

#include "proto/messages.h"

namespace fr {

struct AssembledFrame {
  std::uint64_t frame_id = 0;
  std::uint16_t region_count = 0;
  std::uint64_t declared_points = 0;       // the chunks' point counts, summed
  std::vector<proto::RegionChunk> chunks;  // in region order; only those that arrived
  bool complete = false;
  // A delta map frame (its chunks change the client's block map): never superseded by a newer
  // frame, handed on in order, partial only when its chunks stopped coming.
  bool map = false;
  std::int64_t first_rx_us = 0, last_rx_us = 0;  // client clock
};

struct AssemblerStats {
  std::uint64_t frames_complete = 0;
  std::uint64_t frames_partial = 0;
  std::uint64_t frames_dropped = 0;  // superseded before they were handed on, or never seen
  std::uint64_t late_chunks = 0;     // for a frame already handed on or superseded
  std::uint64_t evicted_frames = 0;  // dropped to stay within the pending bounds
};

struct AssemblerLimits {
  // About a second at 30 Hz: a client busy with its first frame (decoding the whole block map,
  // the first draw) must not lose the delta frames that follow it (measured: 7 frames arrive
  // meanwhile at 1440x1600 on llvmpipe; each lost one costs a resync).
  std::size_t max_pending_frames = 32;
  std::size_t max_pending_bytes = std::size_t{512} << 20;
  std::uint64_t max_frame_id_jump = 1'000'000;  // 9 hours of frames at 30 Hz
  // The points one frame's chunks may declare together: what decoding it may allocate. Twice the
  // largest map a server holds (SurfelMapOptions::max_surfels, 4 M), sent whole by a resync.
  std::uint64_t max_frame_points = 8'000'000;
  // How long a delta map frame waits for its next chunk before it is handed on partial.
  double map_frame_idle_ms = 1000.0;
};

class FrameAssembler {
 public:
  explicit FrameAssembler(double deadline_ms = 100.0, AssemblerLimits limits = {})
      : deadline_us_(deadline_ms * 1000.0), limits_(limits) {}

  // Not OK when the chunk breaks a bound that dropping frames cannot restore (the stream is
  // then unusable: the caller ends the session with this message).
  Status Add(proto::RegionChunk chunk, std::int64_t now_us);
  // The next frame to render, if one is ready at `now_us`.
  std::optional<AssembledFrame> Pop(std::int64_t now_us);
  // Waits up to `timeout_ms` for a ready frame (re-checking deadlines as they expire).
  std::optional<AssembledFrame> WaitPop(double timeout_ms);
  // Wakes a waiting WaitPop (e.g. when the connection closed).
  void Interrupt();

  AssemblerStats stats() const;
  std::size_t pending_bytes() const;

 private:
  std::optional<AssembledFrame> PopLocked(std::int64_t now_us);
  void EvictOldestLocked();
  // When a waiting frame is handed on even if incomplete.
  std::int64_t DeadlineUs(const AssembledFrame& f) const;

  double deadline_us_;
  AssemblerLimits limits_;
  std::size_t pending_bytes_ = 0;
  std::uint64_t newest_seen_ = 0;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::map<std::uint64_t, AssembledFrame> pending_;
  std::uint64_t last_emitted_ = 0;
  bool interrupted_ = false;
  AssemblerStats stats_;
};

}  // namespace fr
