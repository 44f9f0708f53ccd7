#include "foveation/quality_ladder.h"

#include <algorithm>
#include <cmath>

namespace fr::foveation {

const char* QualityStageToString(QualityStage s) {
  switch (s) {
    case QualityStage::kBase:
      return "base";
    case QualityStage::kPeriphery:
      return "periphery";
    case QualityStage::kFarPeripheryDropped:
      return "far-periphery-dropped";
    case QualityStage::kFovea:
      return "fovea";
  }
  return "?";
}

Status QualityLadderOptions::Validate() const {
  if (!(max_periphery_doublings > 0.0 && max_periphery_doublings <= 8.0)) {
    return InvalidArgumentError("max_periphery_doublings must be in (0, 8]");
  }
  if (!(stagger_doublings >= 0.0 && stagger_doublings <= 4.0)) {
    return InvalidArgumentError("stagger_doublings must be in [0, 4]");
  }
  return Status::Ok();
}

QualityLadder::QualityLadder(int regions, double fovea_max_doublings,
                             const QualityLadderOptions& options)
    : regions_(std::max(regions, 2)),
      fovea_max_(std::max(fovea_max_doublings, 1e-3)),
      options_(options),
      periphery_end_(options.stagger_doublings * (std::max(regions, 2) - 2) +
                     options.max_periphery_doublings) {}

double QualityLadder::Lambda(double quality) const {
  return (1.0 - std::clamp(quality, 0.0, 1.0)) * span();
}

RegionAdjustment QualityLadder::Adjust(int region, double quality) const {
  const double lambda = Lambda(quality);
  RegionAdjustment a;
  if (region <= 0) {  // the fovea: only in stage 3
    a.voxel_scale = std::exp2(std::clamp(lambda - periphery_end_ - 1.0, 0.0, fovea_max_));
    return a;
  }
  const int rank = regions_ - 1 - std::min(region, regions_ - 1);
  a.voxel_scale = std::exp2(std::clamp(lambda - rank * options_.stagger_doublings, 0.0,
                                       options_.max_periphery_doublings));
  if (rank == 0) a.keep_fraction = 1.0 - std::clamp(lambda - periphery_end_, 0.0, 1.0);
  return a;
}

QualityStage QualityLadder::Stage(double quality) const {
  const double lambda = Lambda(quality);
  if (lambda <= 0.0) return QualityStage::kBase;
  if (lambda <= periphery_end_) return QualityStage::kPeriphery;
  if (lambda <= periphery_end_ + 1.0) return QualityStage::kFarPeripheryDropped;
  return QualityStage::kFovea;
}

double VoxelKeepHash(std::int64_t x, std::int64_t y, std::int64_t z) {
  std::uint64_t h = static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull;
  h ^= static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
  h ^= static_cast<std::uint64_t>(z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
  h ^= h >> 31;
  h *= 0xff51afd7ed558ccdull;
  h ^= h >> 29;
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);  // 53 bits
}

}  // namespace fr::foveation
