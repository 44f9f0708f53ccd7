// --log-level for every main (header-only: only the mains, which link CLI11, include it).
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "core/log.h"

namespace fr::log {

inline CLI::Option* AddLogLevelOption(CLI::App* app) {
  return app
      ->add_option_function<std::string>(
          "--log-level", [](const std::string& level) { SetLevel(*LevelFromString(level)); },
          "trace | debug | info | warn | error | off (default info)")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
}

}  // namespace fr::log
