// SourcePlayer: plays an RgbdSource over a frame range, paced at the source rate or as fast as
// possible, applying the bad-frame policy. Every pipeline and tool reads frames through it.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "remote_server/sources/rgbd_source.h"

namespace fr {

enum class BadFramePolicy { kSkip, kStop };
const char* BadFramePolicyToString(BadFramePolicy p);
StatusOr<BadFramePolicy> BadFramePolicyFromString(const std::string& s);  // "skip" | "stop"

struct PlaybackOptions {
  // Frames per second to pace delivery at; 0 = the source's nominal rate; < 0 = as fast as
  // possible. Default: as fast as possible (tools); servers pass 0.
  double rate_hz = -1.0;
  std::int64_t first_frame = 0;   // first index played
  std::int64_t frame_count = -1;  // frames to play; -1 = to the end of the source
  bool loop = false;              // restart at first_frame at the end (recorded sources only)
  // After the range (without loop): deliver the last frame this many more times, a camera that
  // stopped (e.g. to measure what a static scene costs once its map is built).
  std::int64_t hold_last_frames = 0;
  BadFramePolicy on_bad_frame = BadFramePolicy::kSkip;
  Status Validate() const;
};

struct PlaybackStats {
  std::int64_t frames_delivered = 0;
  std::int64_t frames_skipped = 0;
  std::vector<std::string> skip_reasons;  // the first 100, each naming its file or frame
};

class SourcePlayer {
 public:
  // `source` is not owned and must outlive the player. `on_skip`, when set, is called with the
  // error of each skipped frame (e.g. to log it).
  SourcePlayer(RgbdSource* source, const PlaybackOptions& options,
               std::function<void(const Status&)> on_skip = {});

  // The next frame in the range. kOutOfRange at the end. With kStop, the first bad frame's
  // error is returned (and playback ends); with kSkip it is counted and playback moves on.
  StatusOr<RgbdFrame> Next();

  const PlaybackStats& stats() const { return stats_; }
  // Time the last ReadFrame() took (reading and decoding, without the pacing wait), ms.
  double last_read_ms() const { return last_read_ms_; }

 private:
  void Pace();

  RgbdSource* source_;
  PlaybackOptions options_;
  std::function<void(const Status&)> on_skip_;
  std::int64_t next_index_;
  std::int64_t played_ = 0;
  std::int64_t last_index_ = -1, held_ = 0;
  bool stopped_ = false;
  std::int64_t start_us_ = -1;
  std::int64_t paced_frames_ = 0;
  PlaybackStats stats_;
  double last_read_ms_ = 0.0;
};

}  // namespace fr
