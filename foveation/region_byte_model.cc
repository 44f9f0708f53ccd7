#include "foveation/region_byte_model.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace fr::foveation {

void RegionByteModel::Observe(const std::vector<RegionObservation>& frame) {
  for (const auto& o : frame) {
    if (o.region < 0 || o.region > 4096) continue;
    if (static_cast<std::size_t>(o.region) >= regions_.size()) regions_.resize(o.region + 1);
    Region& r = regions_[o.region];
    if (o.points_out > 0) {
      const double bpp = static_cast<double>(o.bytes) / static_cast<double>(o.points_out);
      r.bytes_per_point =
          r.bytes_per_point > 0 ? r.bytes_per_point + alpha_ * (bpp - r.bytes_per_point) : bpp;
    }
    // Spacing: only from voxelisations that thinned (before the keep fraction).
    const double kept =
        o.keep_fraction > 0 ? static_cast<double>(o.points_out) / o.keep_fraction : 0.0;
    if (o.voxel_size_m > 0.0 && o.points_in > 0 && kept > 0.0 && kept < 0.95 * o.points_in) {
      const double s = o.voxel_size_m * std::sqrt(kept / static_cast<double>(o.points_in));
      r.spacing_m = r.spacing_m > 0 ? r.spacing_m + alpha_ * (s - r.spacing_m) : s;
    }
  }
}

const RegionByteModel::Region* RegionByteModel::Nearest(int region, bool want_spacing) const {
  const Region* best = nullptr;
  int best_distance = 1 << 30;
  for (int i = 0; i < static_cast<int>(regions_.size()); ++i) {
    const Region& r = regions_[i];
    if ((want_spacing ? r.spacing_m : r.bytes_per_point) <= 0.0) continue;
    const int d = std::abs(i - region);
    if (d < best_distance) best = &r, best_distance = d;
  }
  return best;
}

double RegionByteModel::PredictBytes(int region, std::size_t points_in, double distance_m,
                                     double voxel_m, double keep) const {
  const Region* b = Nearest(region, false);
  const double bpp = b != nullptr ? b->bytes_per_point : kPriorBytesPerPoint;
  double n = static_cast<double>(points_in);
  if (voxel_m > 0.0) {
    const Region* s = Nearest(region, true);
    const double spacing = s != nullptr ? s->spacing_m : distance_m * prior_spacing_per_m_;
    n *= std::min(1.0, (spacing / voxel_m) * (spacing / voxel_m));
  }
  return bpp * n * std::clamp(keep, 0.0, 1.0);
}

}  // namespace fr::foveation
