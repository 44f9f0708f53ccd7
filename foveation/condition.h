// Experimental conditions as data (thesis §3.5.2, digest §5).
//
//   F1   bounds {5, 8, 18}          fovea, parafovea, perifovea, rest
//   F2   bounds {5, 8, 18, 30}      + near peripheral
//   F3   bounds {5, 8, 18, 30, 60}  + mid peripheral; rest = far peripheral
//   F0   no partition: the whole cloud sampled with the far-peripheral voxel
//   FREF the untouched cloud
//   continuous  fovea {5} untouched, every other point thinned to its own acuity spacing
//   custom "5,8,18,30" — any increasing list of bounds in (0, 90) degrees
//   auto[:BASE]  a banded BASE (default F3) under the server's rate controller: the quality
//                ladder (quality_ladder.h) coarsens it, periphery first, to fit the client's link
//
// Object level (thesis §4.5.1; they need the server's object layer):
//   REF  the untouched raw cloud (as FREF)       FOV       F3 bounds on the raw cloud
//   SEMA semantic instances only, untouched      SEMA_FOV  semantic instances, F3 per object
//   GEOM geometric-segment points, untouched     GEOM_FOV  geometric segments, F3 per object
//   MERG merged instances, untouched             MERG_FOV  merged instances, F3 per object
// With _FOV, each object is partitioned on its own (Algorithm 2) and only foreground objects
// may take the fovea's density.
//
// Region i of a banded condition covers eccentricities (bounds[i-1], bounds[i]] (bounds[-1] = 0);
// the last region ("rest") covers everything beyond bounds.back() and is always sampled with
// the far-peripheral MAR (its eccentricity range taken as [max(60, bounds.back()), 110]).
#pragma once

#include <string>
#include <vector>

#include "core/status.h"

namespace fr::foveation {

enum class ConditionKind {
  kBanded,      // F1, F2, F3, custom bounds
  kUniform,     // F0
  kReference,   // FREF
  kContinuous,  // per-point acuity spacing (beyond the thesis)
};

// Inner edge of the far periphery (Table 3.1) and the outer limit of the visual field that
// closes the last region's range for the midpoint/outer-edge readings.
inline constexpr double kFarPeripheryInnerDeg = 60.0;
inline constexpr double kVisualFieldLimitDeg = 110.0;

// Which points an object-level condition streams (kNone: not an object-level condition).
enum class ObjectSelection { kNone, kAll, kSemantic, kGeometric, kMerged };

// Continuous mode makes 1 + the voxel levels a frame uses: the fovea + 5 on the shared datasets.
inline constexpr int kContinuousTypicalRegions = 6;

struct Condition {
  std::string name;
  ConditionKind kind = ConditionKind::kBanded;
  ObjectSelection objects = ObjectSelection::kNone;
  std::vector<double> bounds_deg;  // increasing, in (0, 90); empty for F0 / FREF
  // `auto`: the rate controller picks a quality factor per frame (banded conditions only).
  bool adaptive = false;

  // Regions this condition produces: bounds + 1 for banded; 1 for F0 and FREF; continuous
  // reports 1 + the number of levels used, decided per frame (see FoveatedSampler).
  int banded_region_count() const { return static_cast<int>(bounds_deg.size()) + 1; }
  // The regions a frame of this condition typically has: banded = its bands, continuous =
  // kContinuousTypicalRegions, the others 1. The parallel mode's default number of data streams.
  int typical_region_count() const;
  // Eccentricity range [lo, hi] of banded region i (the rest region as documented above).
  void RegionRangeDeg(int region, double* lo_deg, double* hi_deg) const;
  Status Validate() const;
};

// "F0".."F3", "FREF", "continuous" (case-insensitive), or a custom comma-separated bound list.
StatusOr<Condition> ParseCondition(const std::string& text);
// F0, F1, F2, F3, FREF in the thesis' order.
std::vector<Condition> ThesisConditions();
// REF, SEMA, GEOM, MERG, FOV, SEMA_FOV, GEOM_FOV, MERG_FOV (thesis §4.5.1 order).
std::vector<std::string> ObjectConditionNames();

}  // namespace fr::foveation
