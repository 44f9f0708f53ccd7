// NoisyDepthSource: a recorded source whose exact depth is read through the structured-light
// sensor model (depth_noise.h), as the synthetic room's is with ?noise=kinect. Meant for the
// rendered datasets — ICL-NUIM, Augmented ICL-NUIM — whose clean depth and exact poses are what
// the model needs: a Kinect-class capture of a real room's textures with its ground truth. A real
// capture (7-Scenes, TUM) already carries its own sensor's noise; this adds a second one.
// Deterministic for (seed, frame index), as the synthetic scene's noise.
#pragma once

#include <cstdint>
#include <memory>

#include "remote_server/sources/depth_noise.h"
#include "remote_server/sources/rgbd_source.h"

namespace fr {

class NoisyDepthSource final : public RgbdSource {
 public:
  NoisyDepthSource(std::unique_ptr<RgbdSource> inner, std::uint64_t seed,
                   DepthNoiseOptions options = {});

  const SourceInfo& info() const override { return inner_->info(); }
  StatusOr<RgbdFrame> ReadFrame(std::int64_t index) override;

 private:
  std::unique_ptr<RgbdSource> inner_;
  std::uint64_t seed_;
  DepthNoiseOptions options_;
};

}  // namespace fr
