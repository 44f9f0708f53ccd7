// The project's log: libraries write leveled messages here, mains choose the level
// (--log-level) once. Backed by spdlog (one stderr logger "fr", thread-safe); formatting is
// fmt's ("{}" placeholders), checked at compile time, and skipped for disabled levels.
//
//   fr::log::Warn("session {} closed: {}", id, reason);
#pragma once

#include <string>
#include <utility>

#include <fmt/format.h>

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

}  // namespace fr::log
