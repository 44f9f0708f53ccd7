// One clock for the whole system: microseconds on std::chrono::steady_clock (monotonic, one
// machine). Cross-machine offsets are the protocol's business (Ping/Pong), not this file's.
#pragma once

#include <chrono>
#include <cstdint>

namespace fr {

inline std::int64_t SteadyNowMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Measures one stage: construct, do the work, read ElapsedMs().
class StageTimer {
 public:
  StageTimer() : start_(std::chrono::steady_clock::now()) {}
  double ElapsedMs() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_)
        .count();
  }
  void Restart() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace fr
