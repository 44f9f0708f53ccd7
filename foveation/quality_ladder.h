// QualityLadder: the rate controller's one perceptual knob (docs/rate_control.md §2).
//
// A quality factor q in [0, 1] (1 = the base condition untouched) maps to a ladder position
// λ = (1 − q)·Λ measured in voxel doublings, applied to a banded condition's regions
// 0 (fovea) … R−1 (the rest, far periphery) in the order the eye notices least:
//
//   1. periphery  λ ∈ [0, P]:    region r's voxel is scaled by 2^clamp(λ − k_r·s, 0, D), where
//                                k_r = R−1−r is its rank from the outside: the outermost region
//                                coarsens first, each inner one s doublings later, each at most
//                                D doublings (P = s·(R−2) + D).
//   2. drop       λ ∈ [P, P+1]:  the rest region keeps a fraction 1 − (λ − P) of its voxels
//                                (chosen by a hash of the voxel, so the same ones stay).
//   3. fovea      λ ∈ [P+1, Λ]:  only now the fovea is voxelised, at v0·2^(λ−P−1), up to the
//                                far-peripheral voxel at Λ: F0-like content, the last resort.
//
// Every step is continuous in λ, so a controller can move q in small steps without visible
// jumps, and the fovea loses nothing while the periphery can still give.
#pragma once

#include <cstdint>

#include "core/status.h"

namespace fr::foveation {

enum class QualityStage : std::uint8_t {
  kBase = 0,                 // q = 1: the base condition
  kPeriphery = 1,            // peripheral voxels coarsened
  kFarPeripheryDropped = 2,  // the rest region thinned away
  kFovea = 3,                // the fovea coarsened too
};
const char* QualityStageToString(QualityStage s);

struct QualityLadderOptions {
  // D: the most doublings of a peripheral region's voxel. Default 3 (8x the voxel, 1/64 of the
  // points of a surface).
  double max_periphery_doublings = 3.0;
  // s: how many doublings later each inner region starts than the one outside it. Default 0.5.
  double stagger_doublings = 0.5;
  Status Validate() const;
};

struct RegionAdjustment {
  double voxel_scale = 1.0;    // multiplies the region's voxel (the fovea's is v0 when > 1)
  double keep_fraction = 1.0;  // of the region's voxels (the rest region in stage 2)
};

class QualityLadder {
 public:
  // `regions` >= 2 (fovea + at least one more); `fovea_max_doublings` = log2(v_far / v0) > 0,
  // how far the fovea may coarsen at the very bottom.
  QualityLadder(int regions, double fovea_max_doublings, const QualityLadderOptions& options = {});

  int regions() const { return regions_; }
  // Λ, the ladder's length in doublings.
  double span() const { return periphery_end_ + 1.0 + fovea_max_; }
  RegionAdjustment Adjust(int region, double quality) const;
  QualityStage Stage(double quality) const;

 private:
  double Lambda(double quality) const;
  int regions_;
  double fovea_max_;
  QualityLadderOptions options_;
  double periphery_end_;  // P
};

// Hash of an integer voxel key to [0, 1): the keep-fraction decision of stage 2.
double VoxelKeepHash(std::int64_t x, std::int64_t y, std::int64_t z);

}  // namespace fr::foveation
