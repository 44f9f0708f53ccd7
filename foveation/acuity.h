// The acuity model: minimum angle of resolution (MAR) as a linear function of eccentricity
// (thesis §3.1, Eq. 3.21; Guenter et al. 2012), and the voxel-size chain built on it.
//
// All angles in this file are degrees; distances metres.
#pragma once

#include <string>

#include "core/status.h"

namespace fr::foveation {

// Which eccentricity stands for a region [lo, hi) when the region is given one constant MAR.
// Default kInnerEdge: the region is sampled no coarser than the finest acuity inside it, so the
// piecewise-constant model never drops below what the eye resolves (and the fovea, inner edge
// 0°, gets MAR0 exactly as the thesis' v0 = d0 tan(MAR0) does).
enum class EccentricitySample { kInnerEdge, kMidpoint, kOuterEdge };
const char* EccentricitySampleToString(EccentricitySample s);
StatusOr<EccentricitySample> EccentricitySampleFromString(const std::string& s);

struct AcuityModel {
  // MAR slope m in degrees of MAR per degree of eccentricity. Default 0.022; the literature
  // range 0.022..0.034 (Guenter et al. 2012) is what Validate() accepts.
  double slope = 0.022;
  // MAR at the centre of the fovea: 1 arcminute (20/20 vision).
  double mar0_deg = 1.0 / 60.0;

  // MAR(E) = m·E + MAR0, degrees.
  double MarDeg(double eccentricity_deg) const { return slope * eccentricity_deg + mar0_deg; }
  // The smallest length the eye resolves at `distance_m` and eccentricity E:
  // s(d, E) = d · tan(MAR(E)) (Eq. 3.17). The one spacing equation of the project: the banded
  // regions' voxel sizes (BaseVoxelSizeM, ChainedVoxelSizeM) and the continuous mode's
  // per-point spacing (SmallAngleSpacing) are this function.
  double SpacingM(double distance_m, double eccentricity_deg) const;
  Status Validate() const;
};

// s(d, E) of AcuityModel::SpacingM in the form the continuous mode evaluates per point, with E
// in radians and tan(MAR) replaced by MAR: MAR is at most 6.1° over the whole field (slope 0.034
// at E = 180°; 4.0° at the default 0.022), where tan(x) = x within 0.4 % (0.16 %). Both forms are
// in one place so that the small-angle step is visible and tested
// (AcuityTest.SmallAngleSpacingMatchesTheExactForm).
struct SmallAngleSpacing {
  float slope = 0.0f;     // dimensionless: radians of MAR per radian of eccentricity
  float mar0_rad = 0.0f;  // MAR at the centre, radians

  explicit SmallAngleSpacing(const AcuityModel& acuity);
  float SpacingM(float distance_m, float eccentricity_rad) const {
    return distance_m * (slope * eccentricity_rad + mar0_rad);
  }
};

// The eccentricity that represents the region [lo_deg, hi_deg] under `sample`.
double RepresentativeEccentricityDeg(double lo_deg, double hi_deg, EccentricitySample sample);

// v0 = d0 · tan(MAR0): the smallest resolvable length at distance d0 (Eq. 3.17, 3.20).
double BaseVoxelSizeM(const AcuityModel& acuity, double d0_m);
// v_n = (MAR_n / MAR_{n-1}) · v_{n-1}, i.e. v_n = v0 · MAR_n / MAR0 (Eq. 3.21).
double ChainedVoxelSizeM(const AcuityModel& acuity, double v0_m, double eccentricity_deg);

}  // namespace fr::foveation
