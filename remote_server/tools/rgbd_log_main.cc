// rgbd_log: inspect, convert, export and back-project any RGB-D source. One file per
// subcommand (rgbd_log/): this main only registers them and runs the one named.
//
//   rgbd_log info [--json] <uri>          frames, resolution, intrinsics, depth range, ground truth
//   rgbd_log convert <uri> <out.klg>      record any source as an ElasticFusion .klg log
//   rgbd_log export <uri> <dir>           write any source in the ICL-NUIM / TUM layout
//   rgbd_log cloud <uri> --frame N <out.ply>   back-projected coloured cloud (world frame if posed)
//   rgbd_log fuse <uri> <out.ply> [--pose track|gt] [--compare-opencv] [--json F]
//                                         surfel fusion: the map as PLY, ATE/RPE, fps, memory
//   rgbd_log objects <uri> [--detector-model M] [--every N] [--json F] [--save-dir D]
//                                         object layer: what is detected and segmented, and how
//                                         fast
//   rgbd_log ate <estimate> <reference> [--max-gap s] [--json F]
//                                         two TUM-format trajectories: ATE and RPE
#include <vector>

#include <CLI/CLI.hpp>

#include "core/frame_memory_cli.h"
#include "core/log_cli.h"
#include "remote_server/tools/rgbd_log/commands.h"
#include "remote_server/tools/source_cli.h"

int main(int argc, char** argv) {
  namespace cmd = fr::rgbd_log;
  CLI::App app{"rgbd_log: inspect, convert, export and back-project RGB-D sources"};
  app.require_subcommand(1);
  fr::SourceCli cli;
  const std::vector<cmd::Subcommand> commands = {
      cmd::AddInfoCommand(&app, &cli),   cmd::AddConvertCommand(&app, &cli),
      cmd::AddExportCommand(&app, &cli), cmd::AddCloudCommand(&app, &cli),
      cmd::AddFuseCommand(&app, &cli),   cmd::AddObjectsCommand(&app, &cli),
      cmd::AddAteCommand(&app)};
  fr::FrameMemoryOption frame_memory;  // fuse and objects allocate frame-sized buffers per frame
  frame_memory.AddTo(&app);
  fr::log::AddLogLevelOption(&app);
  CLI11_PARSE(app, argc, argv);
  frame_memory.Apply();
  if (const fr::Status s = cli.Finish(); !s.ok()) return cmd::Fail(s);
  for (const cmd::Subcommand& c : commands) {
    if (c.app->parsed()) return c.run();
  }
  return 2;  // require_subcommand(1) makes this unreachable
}
