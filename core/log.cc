#include "core/log.h"

#include "core/clock.h"

#include <memory>

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

namespace fr::log {
namespace {

spdlog::level::level_enum ToSpdlog(Level level) {
  switch (level) {
    case Level::kTrace:
      return spdlog::level::trace;
    case Level::kDebug:
      return spdlog::level::debug;
    case Level::kInfo:
      return spdlog::level::info;
    case Level::kWarn:
      return spdlog::level::warn;
    case Level::kError:
      return spdlog::level::err;
    case Level::kOff:
      return spdlog::level::off;
  }
  return spdlog::level::info;
}

spdlog::logger& Logger() {
  // Built on first use (thread-safe static): stderr, "[time] [level] message".
  static const std::shared_ptr<spdlog::logger> logger = [] {
    auto l =
        std::make_shared<spdlog::logger>("fr", std::make_shared<spdlog::sinks::stderr_sink_mt>());
    l->set_pattern("[%H:%M:%S.%e] [%l] %v");
    l->set_level(spdlog::level::info);
    l->flush_on(spdlog::level::trace);  // stderr lines appear as they are written
    return l;
  }();
  return *logger;
}

}  // namespace

const char* LevelToString(Level level) {
  switch (level) {
    case Level::kTrace:
      return "trace";
    case Level::kDebug:
      return "debug";
    case Level::kInfo:
      return "info";
    case Level::kWarn:
      return "warn";
    case Level::kError:
      return "error";
    case Level::kOff:
      return "off";
  }
  return "?";
}

StatusOr<Level> LevelFromString(const std::string& text) {
  for (Level l :
       {Level::kTrace, Level::kDebug, Level::kInfo, Level::kWarn, Level::kError, Level::kOff}) {
    if (text == LevelToString(l)) return l;
  }
  return InvalidArgumentError("log level '" + text +
                              "' is not one of trace, debug, info, warn, error, off");
}

void SetLevel(Level level) { Logger().set_level(ToSpdlog(level)); }

bool Enabled(Level level) { return Logger().should_log(ToSpdlog(level)); }

void Write(Level level, const std::string& message) { Logger().log(ToSpdlog(level), message); }

bool LimitedLog::Admit(std::uint64_t* suppressed) {
  const std::int64_t now = SteadyNowMicros();
  std::lock_guard<std::mutex> lock(mutex_);
  if (!window_.Allow(now)) {
    ++suppressed_;
    ++suppressed_total_;
    return false;
  }
  *suppressed = suppressed_;
  suppressed_ = 0;
  return true;
}

std::uint64_t LimitedLog::suppressed_total() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return suppressed_total_;
}

}  // namespace fr::log
