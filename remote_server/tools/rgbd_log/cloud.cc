// rgbd_log cloud <uri> --frame N <out.ply>: one frame's back-projected coloured cloud (in the
// world frame when the frame has a pose).
#include <cstdio>
#include <memory>

#include "core/ply_io.h"
#include "remote_server/sources/back_projection.h"
#include "remote_server/sources/source_factory.h"
#include "remote_server/tools/rgbd_log/commands.h"

namespace fr::rgbd_log {
namespace {

int RunCloud(const std::string& uri, std::int64_t frame_index, const std::string& out,
             const SourceCli& cli) {
  auto source = OpenSource(uri, cli.source);
  if (!source.ok()) return Fail(source.status());
  auto frame = (*source)->ReadFrame(frame_index);
  if (!frame.ok()) return Fail(frame.status());
  BackProjector projector(frame->intrinsics);
  PointCloud cloud;
  projector.Project(*frame, {}, &cloud);
  const Status s = WritePly(out, cloud);
  if (!s.ok()) return Fail(s);
  std::printf("wrote %zu points of frame %lld (%s frame) to %s\n", cloud.size(),
              static_cast<long long>(frame_index), frame->T_world_camera ? "world" : "camera",
              out.c_str());
  return 0;
}

}  // namespace

Subcommand AddCloudCommand(CLI::App* app, SourceCli* cli) {
  struct Args {
    std::string uri, out;
    std::int64_t frame = 0;
  };
  auto args = std::make_shared<Args>();
  auto* sub = app->add_subcommand("cloud", "write one frame's back-projected cloud as PLY");
  sub->add_option("uri", args->uri, "source URI")->required();
  sub->add_option("--frame", args->frame, "frame index")->required();
  sub->add_option("out", args->out, "output .ply file")->required();
  cli->AddTo(sub, false);
  return {sub, [args, cli] { return RunCloud(args->uri, args->frame, args->out, *cli); }};
}

}  // namespace fr::rgbd_log
