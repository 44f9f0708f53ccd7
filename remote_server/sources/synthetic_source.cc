#include "remote_server/sources/synthetic_source.h"

#include <cmath>

#include "core/thread_priority.h"
#include "remote_server/sources/depth_noise.h"

namespace fr {

StatusOr<std::unique_ptr<SyntheticSource>> SyntheticSource::Open(const std::string& scene,
                                                                 const SourceOptions& options,
                                                                 const std::string& uri) {
  FR_ASSIGN_OR_RETURN(SyntheticSceneOptions o, SyntheticScene::OptionsForScene(scene));
  o.seed = options.seed;
  o.render_nice = options.synthetic_render_nice;
  o.intrinsics.width = options.width;
  o.intrinsics.height = options.height;
  // Keep the field of view of the 640x480 default when another size is asked for, unless one
  // is asked for: f = (w / 2) / tan(hfov / 2).
  o.intrinsics.fx = o.intrinsics.fy =
      options.synthetic_hfov_deg > 0.0
          ? 0.5 * options.width / std::tan(0.5 * options.synthetic_hfov_deg * M_PI / 180.0)
          : 525.0 * options.width / 640.0;
  o.intrinsics.cx = (options.width - 1) / 2.0;
  o.intrinsics.cy = (options.height - 1) / 2.0;
  if (!options.intrinsics.empty()) {
    return InvalidArgumentError(
        "synthetic source: intrinsics are fixed by width/height, "
        "an intrinsics override is not supported");
  }
  FR_RETURN_IF_ERROR(o.Validate().WithContext(uri));
  auto src = std::unique_ptr<SyntheticSource>(new SyntheticSource(o));
  src->noisy_ = options.depth_noise == "kinect";
  src->speed_ = options.synthetic_speed;
  src->info_.uri = uri;
  src->info_.kind = "synthetic";
  src->info_.intrinsics = o.intrinsics;
  src->info_.frame_count = options.synthetic_frames;
  src->info_.has_ground_truth = true;
  src->info_.nominal_rate_hz = o.rate_hz;
  return src;
}

StatusOr<RgbdFrame> SyntheticSource::ReadFrameWithLabels(std::int64_t index, cv::Mat* labels) {
  if (index < 0 || index >= info_.frame_count) {
    return OutOfRangeError("synthetic: frame " + std::to_string(index) + " is past the end (" +
                           std::to_string(info_.frame_count) + " frames)");
  }
  RgbdFrame f;
  f.index = index;
  const double t_s = static_cast<double>(index) / info_.nominal_rate_hz;
  f.timestamp_us = std::llround(t_s * 1e6);
  f.intrinsics = info_.intrinsics;
  // The scene's clock runs `speed` times faster than the frames' (a faster camera and ball).
  const double scene_t = SceneTimeS(index);
  f.T_world_camera = scene_.CameraPose(scene_t);
  scene_.Render(scene_t, *f.T_world_camera, &f.rgb, &f.depth_m, labels);
  if (noisy_) {
    // On the render's two threads and at its priority (the noise was most of a noisy frame:
    // BM_SyntheticFrame/noise).
    cv::Mat noisy(f.depth_m.size(), CV_32FC1);
    RunHalvesOnTwoThreads(f.depth_m.rows, scene_.options().render_nice, [&](int begin, int end) {
      ApplyStructuredLightNoiseToRows(f.depth_m, f.intrinsics, DepthNoiseOptions{},
                                      scene_.options().seed, index, begin, end, &noisy);
    });
    f.depth_m = noisy;
  }
  return f;
}

StatusOr<RgbdFrame> SyntheticSource::ReadFrame(std::int64_t index) {
  return ReadFrameWithLabels(index, nullptr);
}

}  // namespace fr
