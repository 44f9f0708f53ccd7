// rgbd_log's subcommands, one file each: every Add*Command registers its subcommand and
// options on the app and returns it with the function that runs it (rgbd_log_main.cc picks the
// one the command line named).
#pragma once

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

#include "core/status.h"
#include "remote_server/tools/source_cli.h"

namespace fr::rgbd_log {

struct Subcommand {
  CLI::App* app = nullptr;
  std::function<int()> run;  // the process exit code
};

// `cli` (the source and playback options, shared) outlives the returned runners.
Subcommand AddInfoCommand(CLI::App* app, SourceCli* cli);
Subcommand AddConvertCommand(CLI::App* app, SourceCli* cli);  // -> .klg
Subcommand AddExportCommand(CLI::App* app, SourceCli* cli);   // -> ICL-NUIM / TUM layout
Subcommand AddCloudCommand(CLI::App* app, SourceCli* cli);
Subcommand AddFuseCommand(CLI::App* app, SourceCli* cli);
Subcommand AddObjectsCommand(CLI::App* app, SourceCli* cli);
Subcommand AddAteCommand(CLI::App* app);  // two trajectory files, no source

// Prints "rgbd_log: <status>" and returns 1.
int Fail(const Status& s);
// The SourcePlayer callback for a skipped bad frame.
void LogSkip(const Status& s);

}  // namespace fr::rgbd_log
