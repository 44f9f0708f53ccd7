#include "remote_server/sources/source_player.h"

#include <thread>

#include "core/clock.h"

namespace fr {

const char* BadFramePolicyToString(BadFramePolicy p) {
  return p == BadFramePolicy::kSkip ? "skip" : "stop";
}

StatusOr<BadFramePolicy> BadFramePolicyFromString(const std::string& s) {
  if (s == "skip") return BadFramePolicy::kSkip;
  if (s == "stop") return BadFramePolicy::kStop;
  return InvalidArgumentError("on-bad-frame must be 'skip' or 'stop', got '" + s + "'");
}

Status PlaybackOptions::Validate() const {
  if (first_frame < 0) {
    return InvalidArgumentError("first_frame must be >= 0, got " + std::to_string(first_frame));
  }
  if (frame_count < -1 || frame_count == 0) {
    return InvalidArgumentError("frame_count must be > 0 or -1 (all), got " +
                                std::to_string(frame_count));
  }
  if (hold_last_frames < 0) {
    return InvalidArgumentError("hold_last_frames must be >= 0, got " +
                                std::to_string(hold_last_frames));
  }
  return Status::Ok();
}

SourcePlayer::SourcePlayer(RgbdSource* source, const PlaybackOptions& options,
                           std::function<void(const Status&)> on_skip)
    : source_(source),
      options_(options),
      on_skip_(std::move(on_skip)),
      next_index_(options.first_frame) {}

void SourcePlayer::Pace() {
  double rate = options_.rate_hz;
  if (rate == 0.0) rate = source_->info().nominal_rate_hz;
  if (rate <= 0.0) return;
  const std::int64_t now = SteadyNowMicros();
  if (start_us_ < 0) start_us_ = now;
  const auto due = start_us_ + static_cast<std::int64_t>(paced_frames_ * 1e6 / rate);
  if (due > now) std::this_thread::sleep_for(std::chrono::microseconds(due - now));
  ++paced_frames_;
}

StatusOr<RgbdFrame> SourcePlayer::Next() {
  const std::int64_t total = source_->info().frame_count;
  while (!stopped_) {
    bool ended = options_.frame_count >= 0 && played_ >= options_.frame_count;
    if (!ended && total >= 0 && next_index_ >= total) {
      if (!options_.loop || next_index_ == options_.first_frame) {
        ended = true;
      } else {
        next_index_ = options_.first_frame;
      }
    }
    std::int64_t index;
    if (ended) {
      if (last_index_ < 0 || held_ >= options_.hold_last_frames) break;
      index = last_index_;
      ++held_;
    } else {
      index = next_index_++;
      ++played_;
    }
    Pace();  // wait for the frame's slot first, so a frame is delivered as soon as it is read
    const StageTimer read_timer;
    auto frame = source_->ReadFrame(index);
    last_read_ms_ = read_timer.ElapsedMs();
    if (frame.ok()) {
      ++stats_.frames_delivered;
      last_index_ = index;
      return frame;
    }
    if (frame.status().code() == StatusCode::kOutOfRange) break;
    if (options_.on_bad_frame == BadFramePolicy::kStop) {
      stopped_ = true;
      return frame.status();
    }
    ++stats_.frames_skipped;
    if (stats_.skip_reasons.size() < 100) stats_.skip_reasons.push_back(frame.status().ToString());
    if (on_skip_) on_skip_(frame.status());
  }
  stopped_ = true;
  return OutOfRangeError("end of playback");
}

}  // namespace fr
