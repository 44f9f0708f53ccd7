#include "foveation/acuity.h"

#include <cmath>

#include "core/units.h"

namespace fr::foveation {

namespace {}

const char* EccentricitySampleToString(EccentricitySample s) {
  switch (s) {
    case EccentricitySample::kInnerEdge:
      return "inner";
    case EccentricitySample::kMidpoint:
      return "mid";
    case EccentricitySample::kOuterEdge:
      return "outer";
  }
  return "inner";
}

StatusOr<EccentricitySample> EccentricitySampleFromString(const std::string& s) {
  if (s == "inner") return EccentricitySample::kInnerEdge;
  if (s == "mid") return EccentricitySample::kMidpoint;
  if (s == "outer") return EccentricitySample::kOuterEdge;
  return InvalidArgumentError("eccentricity sample must be inner, mid or outer, got '" + s + "'");
}

Status AcuityModel::Validate() const {
  if (slope < 0.022 - 1e-12 || slope > 0.034 + 1e-12) {
    return InvalidArgumentError("acuity slope m must be in [0.022, 0.034] (Guenter et al.), got " +
                                std::to_string(slope));
  }
  if (!(mar0_deg > 0.0) || mar0_deg > 1.0) {
    return InvalidArgumentError("MAR0 must be in (0, 1] degrees, got " + std::to_string(mar0_deg));
  }
  return Status::Ok();
}

double RepresentativeEccentricityDeg(double lo_deg, double hi_deg, EccentricitySample sample) {
  switch (sample) {
    case EccentricitySample::kInnerEdge:
      return lo_deg;
    case EccentricitySample::kMidpoint:
      return 0.5 * (lo_deg + hi_deg);
    case EccentricitySample::kOuterEdge:
      return hi_deg;
  }
  return lo_deg;
}

double AcuityModel::SpacingM(double distance_m, double eccentricity_deg) const {
  return distance_m * std::tan(DegToRad(MarDeg(eccentricity_deg)));
}

SmallAngleSpacing::SmallAngleSpacing(const AcuityModel& acuity)
    : slope(static_cast<float>(acuity.slope)),
      mar0_rad(static_cast<float>(DegToRad(acuity.mar0_deg))) {}

double BaseVoxelSizeM(const AcuityModel& acuity, double d0_m) { return acuity.SpacingM(d0_m, 0.0); }

double ChainedVoxelSizeM(const AcuityModel& acuity, double v0_m, double eccentricity_deg) {
  return v0_m * acuity.MarDeg(eccentricity_deg) / acuity.mar0_deg;
}

}  // namespace fr::foveation
