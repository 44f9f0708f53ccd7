// Command-line flags for choosing and playing a source, shared by every program that reads one
// (rgbd_log, remote_server), so the flags are spelled and documented once.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "remote_server/sources/source_options.h"
#include "remote_server/sources/source_player.h"

namespace fr {

struct SourceCli {
  SourceOptions source;
  PlaybackOptions playback;
  std::string on_bad_frame = "skip";

  // Adds --depth-scale, --max-gap, --intrinsics, --width, --height, --seed, --synthetic-frames,
  // --first, --count, --rate, --loop, --on-bad-frame to `app`.
  void AddTo(CLI::App* app, bool with_playback = true);
  // Validates and converts the string flags; call after parsing.
  Status Finish();
};

}  // namespace fr
