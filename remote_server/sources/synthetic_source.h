// SyntheticSource: frames of SyntheticScene along its camera trajectory, with exact poses;
// exact depth, or with `noise=kinect` a structured-light sensor's (depth_noise.h), and with
// `speed=s` the trajectory s times faster.
#pragma once

#include <memory>
#include <string>

#include "remote_server/sources/rgbd_source.h"
#include "remote_server/sources/source_options.h"
#include "remote_server/sources/synthetic_scene.h"

namespace fr {

class SyntheticSource final : public RgbdSource {
 public:
  // `scene` as in SyntheticScene::OptionsForScene; seed and frame count from `options`.
  static StatusOr<std::unique_ptr<SyntheticSource>> Open(const std::string& scene,
                                                         const SourceOptions& options,
                                                         const std::string& uri);

  const SourceInfo& info() const override { return info_; }
  StatusOr<RgbdFrame> ReadFrame(std::int64_t index) override;
  const SyntheticScene& scene() const { return scene_; }
  // The scene's time at frame `index` (the ball's and the camera's position).
  double SceneTimeS(std::int64_t index) const {
    return static_cast<double>(index) / info_.nominal_rate_hz * speed_;
  }

  // Also renders the per-pixel object label image (CV_16UC1, SyntheticScene::ObjectId).
  StatusOr<RgbdFrame> ReadFrameWithLabels(std::int64_t index, cv::Mat* labels);

 private:
  SyntheticSource(const SyntheticSceneOptions& o) : scene_(o) {}
  SyntheticScene scene_;
  SourceInfo info_;
  bool noisy_ = false;
  double speed_ = 1.0;
};

}  // namespace fr
