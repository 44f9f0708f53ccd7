// RegionByteModel: predicts the encoded bytes of a banded frame's regions for voxel sizes not
// tried yet, so that the rate controller can pick the quality factor of a frame before sampling
// it (docs/rate_control.md §3). Learned online from the frames actually encoded.
//
// Region r's input points lie at an effective spacing s_r (metres): voxelising at v keeps
//     n_out(v) = n_in · min(1, (s_r / v)²)                      (a surface: 2-D density)
// points, of which a keep fraction k survives the ladder's thinning, and each costs b_r bytes:
//     bytes_r(v, k) = b_r · k · n_out(v).
// Every encoded frame updates s_r = v·sqrt(n_out / n_in) (when voxelisation thinned at all) and
// b_r = bytes / n_out by exponential averaging; unseen regions borrow from their neighbours,
// and before any observation s_r = d_r·σ (σ: the source's spacing per metre, 1/f for a camera).
#pragma once

#include <cstddef>
#include <vector>

namespace fr::foveation {

struct RegionObservation {
  int region = 0;
  std::size_t points_in = 0, points_out = 0;  // before and after sampling (and thinning)
  double voxel_size_m = 0.0;                  // 0 = untouched
  double keep_fraction = 1.0;
  std::size_t bytes = 0;
};

class RegionByteModel {
 public:
  // `smoothing` in (0, 1]: weight of a new observation. `spacing_per_metre`: the prior spacing
  // of a region never seen thinned, per metre of its distance (RegionPlan::distance_m).
  explicit RegionByteModel(double smoothing = 0.3, double spacing_per_metre = 1.0 / 525.0)
      : alpha_(smoothing), prior_spacing_per_m_(spacing_per_metre) {}

  void Observe(const std::vector<RegionObservation>& frame);
  // Bytes of region `region` with `points_in` input points at `distance_m` from the eye at
  // voxel `voxel_m` (0 = untouched) keeping `keep` of its voxels.
  double PredictBytes(int region, std::size_t points_in, double distance_m, double voxel_m,
                      double keep) const;
  // Whether any frame was observed.
  bool trained() const { return !regions_.empty(); }

 private:
  struct Region {
    double spacing_m = 0.0;        // s_r; 0 = not seen thinned yet
    double bytes_per_point = 0.0;  // b_r; 0 = not seen yet
  };
  const Region* Nearest(int region, bool want_spacing) const;
  double alpha_;
  double prior_spacing_per_m_;
  std::vector<Region> regions_;
};

// Bytes per point assumed before anything was observed (Draco with colour, ~11-bit positions).
inline constexpr double kPriorBytesPerPoint = 6.0;

}  // namespace fr::foveation
