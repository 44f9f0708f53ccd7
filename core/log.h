// The project's log: libraries write leveled messages here, mains choose the level
// (--log-level) once. Backed by spdlog (one stderr logger "fr", thread-safe); formatting is
// fmt's ("{}" placeholders), checked at compile time, and skipped for disabled levels.
//
//   fr::log::Warn("session {} closed: {}", id, reason);
#pragma once

#include <cstdint>
#include <mutex>
#include <string>
#include <utility>

#include <fmt/format.h>

#include "core/rate_window.h"
#include "core/status.h"

namespace fr::log {

enum class Level { kTrace, kDebug, kInfo, kWarn, kError, kOff };

const char* LevelToString(Level level);
// "trace", "debug", "info", "warn", "error", "off".
StatusOr<Level> LevelFromString(const std::string& text);

// Messages below `level` are dropped. Default kInfo.
void SetLevel(Level level);
bool Enabled(Level level);
// Writes one line at `level` (no trailing newline needed).
void Write(Level level, const std::string& message);

template <typename... Args>
void Log(Level level, fmt::format_string<Args...> format, Args&&... args) {
  if (!Enabled(level)) return;
  Write(level, fmt::format(format, std::forward<Args>(args)...));
}
template <typename... Args>
void Debug(fmt::format_string<Args...> format, Args&&... args) {
  Log(Level::kDebug, format, std::forward<Args>(args)...);
}
template <typename... Args>
void Info(fmt::format_string<Args...> format, Args&&... args) {
  Log(Level::kInfo, format, std::forward<Args>(args)...);
}
template <typename... Args>
void Warn(fmt::format_string<Args...> format, Args&&... args) {
  Log(Level::kWarn, format, std::forward<Args>(args)...);
}
template <typename... Args>
void Error(fmt::format_string<Args...> format, Args&&... args) {
  Log(Level::kError, format, std::forward<Args>(args)...);
}

// A log for lines a peer can cause at will (refused joins, failed authentication): at most
// `per_second` lines in each one-second window; the next line written says how many were
// suppressed. Thread-safe.
class LimitedLog {
 public:
  explicit LimitedLog(int per_second) : window_(per_second) {}
  // Whether a line may be written now; `*suppressed` is set to the lines dropped since the last
  // one written (and reset).
  bool Admit(std::uint64_t* suppressed);
  std::uint64_t suppressed_total() const;

  template <typename... Args>
  void Warn(fmt::format_string<Args...> format, Args&&... args) {
    std::uint64_t suppressed = 0;
    if (!Enabled(Level::kWarn) || !Admit(&suppressed)) return;
    std::string line = fmt::format(format, std::forward<Args>(args)...);
    if (suppressed > 0) line += fmt::format(" ({} similar lines suppressed)", suppressed);
    Write(Level::kWarn, line);
  }

 private:
  mutable std::mutex mutex_;
  RateWindow window_;
  std::uint64_t suppressed_ = 0, suppressed_total_ = 0;
};

}  // namespace fr::log
