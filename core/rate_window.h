// At most `limit` events in each window of `window_us` microseconds; the window restarts with
// the first event after it ends (or when the clock goes back). Not thread-safe.
#pragma once

#include <cstdint>

namespace fr {

class RateWindow {
 public:
  RateWindow(int limit, std::int64_t window_us = 1'000'000)
      : limit_(limit), window_us_(window_us) {}
  // Counts an event at `now_us`; false when it is over the window's allowance.
  bool Allow(std::int64_t now_us) {
    Roll(now_us);
    return ++count_ <= limit_;
  }
  // Whether an event now would be over the allowance (counts nothing).
  bool Exhausted(std::int64_t now_us) {
    Roll(now_us);
    return count_ >= limit_;
  }
  // Microseconds until the window ends (0 when it has).
  std::int64_t RemainingUs(std::int64_t now_us) const {
    const std::int64_t left = start_us_ + window_us_ - now_us;
    return left > 0 ? left : 0;
  }
  bool Expired(std::int64_t now_us) const { return now_us - start_us_ >= window_us_; }

 private:
  void Roll(std::int64_t now_us) {
    if (now_us - start_us_ >= window_us_ || now_us < start_us_) start_us_ = now_us, count_ = 0;
  }
  int limit_;
  std::int64_t window_us_;
  std::int64_t start_us_ = INT64_MIN / 2;
  int count_ = 0;
};

}  // namespace fr
