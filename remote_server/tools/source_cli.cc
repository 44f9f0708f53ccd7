#include "remote_server/tools/source_cli.h"

namespace fr {

void SourceCli::AddTo(CLI::App* app, bool with_playback) {
  app->add_option("--depth-scale", source.depth_scale,
                  "stored depth units per metre (0 = format default: ICL/TUM 5000, others 1000)");
  app->add_option("--max-gap", source.max_gap_s,
                  "max timestamp gap in s when associating rgb/depth/poses (default 0.02)");
  app->add_option(
      "--intrinsics", source.intrinsics,
      "preset (icl, tum, fr1, fr2, fr3, 7scenes), 'fx,fy,cx,cy[,k1,k2,p1,p2]' or a file");
  app->add_option("--width", source.width, "image width for formats that do not store it (.klg)");
  app->add_option("--height", source.height, "image height for formats that do not store it");
  app->add_option("--seed", source.seed, "synthetic scene seed");
  app->add_option("--synthetic-frames", source.synthetic_frames,
                  "synthetic scene length in frames");
  if (!with_playback) return;
  app->add_option("--first", playback.first_frame, "first frame index to play (default 0)");
  app->add_option("--count", playback.frame_count, "frames to play (-1 = all)");
  app->add_option("--rate", playback.rate_hz,
                  "playback rate in Hz (0 = source rate, < 0 = as fast as possible)");
  app->add_flag("--loop", playback.loop, "restart at --first at the end of a recorded source");
  app->add_option("--hold-last", playback.hold_last_frames,
                  "after the last frame, deliver it N more times (a camera that stopped)");
  app->add_option("--on-bad-frame", on_bad_frame, "skip|stop: what a bad frame does to playback");
}

Status SourceCli::Finish() {
  FR_ASSIGN_OR_RETURN(playback.on_bad_frame, BadFramePolicyFromString(on_bad_frame));
  FR_RETURN_IF_ERROR(source.Validate());
  return playback.Validate();
}

}  // namespace fr
