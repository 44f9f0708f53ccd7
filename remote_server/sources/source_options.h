// Options shared by every source. Each field can also be set in the URI's query
// ("icl:/data/lr?depth_scale=5000&max_gap_s=0.02"); the query wins over the struct.
#pragma once

#include <cstdint>
#include <string>

#include "core/status.h"

namespace fr {

struct SourceOptions {
  // Divisor from the stored 16-bit depth to metres. 0 = the format's default
  // (ICL-NUIM/TUM: 5000; 7-Scenes, .klg, OpenNI2: 1000).
  double depth_scale = 0.0;
  // Largest timestamp difference in seconds accepted when associating rgb.txt with depth.txt
  // and frames with ground-truth poses (TUM's associate.py uses 0.02).
  double max_gap_s = 0.02;
  // Intrinsics override: a preset name (icl, tum, fr1, fr2, fr3, 7scenes), values
  // "fx,fy,cx,cy[,k1,k2,p1,p2]", or a file (one line "fx fy cx cy[...]" or a 3x3 K matrix).
  // Empty = the dataset's calibration file when present, else the format's preset.
  std::string intrinsics;
  // How the colour image relates to the depth image (URI key "colour"): "" = the format's
  // default, "registered" = as stored, already on the depth camera's pixels (every format but
  // 7-Scenes), "kinect1" = the raw colour camera of a Kinect v1 beside its depth camera,
  // resampled onto the depth pixels (the 7-Scenes default; colour_registration.h).
  std::string colour_camera;
  // The depth folder of an Open3D / Redwood layout (URI key "depth"; open3d only): "" = depth/.
  // Open3D's Augmented ICL-NUIM folders hold the renders' clean depth in depth/ and the same
  // frames through a simulated Kinect in depth_noisy/ (open3d_source.h).
  std::string depth_folder;
  // Image size for formats that do not store it (.klg). Datasets read it from their images.
  int width = 640;
  int height = 480;
  // Synthetic scene: random seed and number of frames, and how fast the camera and the ball
  // move (1 = the default trajectory; 2 = twice as far per frame).
  std::uint32_t seed = 1;
  std::int64_t synthetic_frames = 900;
  // Depth noise (URI key "noise"): "none" = the depth as stored or rendered, "kinect" = read
  // through a structured-light sensor's model (depth_noise.h; drawn from `seed` and the frame
  // index) — the synthetic room's, or a recorded source's clean renders (noisy_depth_source.h).
  std::string depth_noise = "none";
  double synthetic_speed = 1.0;
  // The synthetic camera's horizontal field of view in degrees; 0 = a Kinect v1's (525 px focal
  // length at 640 px, 62.7°) at any size. Square pixels, the principal point at the centre.
  double synthetic_hfov_deg = 0.0;
  // The synthetic scene renders its frames at this nice value (0 = the caller's priority;
  // SyntheticSceneOptions::render_nice). Servers set kServerSyntheticRenderNice: the emulated
  // camera, unlike a real one, costs the host CPU, and should not take it from the pipeline.
  int synthetic_render_nice = 0;

  Status Validate() const;
};

// The nice value a server's synthetic camera renders at (remote_server, and fr_bench's
// in-process servers, which measure it): beneath the pipeline (docs/rendering.md).
inline constexpr int kServerSyntheticRenderNice = 10;

// The options a server opens its source with: the defaults, the synthetic camera beneath the
// pipeline.
inline SourceOptions ServerSourceOptions() {
  SourceOptions o;
  o.synthetic_render_nice = kServerSyntheticRenderNice;
  return o;
}

}  // namespace fr
