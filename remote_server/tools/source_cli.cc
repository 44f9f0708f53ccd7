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
  // --image-*: the clients' --width/--height are render sizes.
  app->add_option("--image-width", source.width,
                  "image width for formats that do not store it (.klg)");
  app->add_option("--image-height", source.height,
                  "image height for formats that do not store it (.klg)");
  app->add_option("--seed", source.seed, "synthetic scene seed");
  app->add_option("--synthetic-frames", source.synthetic_frames,
                  "synthetic scene length in frames");
  if (!with_playback) return;
  app->add_option("--first", playback.first_frame, "first frame index to play (default 0)");
  app->add_option("--count", playback.frame_count, "frames to play (-1 = all)");
  app->add_option("--rate", playback.rate_hz,
                  "playback rate in Hz (0 = source rate, < 0 = as fast as possible)");
  // One option with two names: giving both is an error, not "the last one wins".
  app->add_flag("--loop,!--no-loop", playback.loop,
                "restart (or not) at --first at the end of a recorded source")
      ->multi_option_policy(CLI::MultiOptionPolicy::Throw);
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
