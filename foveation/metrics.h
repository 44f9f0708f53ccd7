// Quality and data-reduction metrics between a reference cloud (e.g. FREF) and a test cloud
// (e.g. F2) of the same frame (thesis §3.5.3, Eq. 3.27–3.31; MPEG pc_error D1/D2).
//
// Conventions: distances in metres; PSNR in dB, capped at kMaxPsnrDb (identical clouds give
// exactly kMaxPsnrDb); "symmetric" = the worse of the two directions (ref→test, test→ref).
// Thread safety: all functions are pure; PointKdTree is safe for concurrent queries.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "core/point_cloud.h"
#include "core/status.h"
#include "core/visual_field.h"
#include "foveation/acuity.h"
#include "foveation/gaze.h"

namespace fr::foveation {

inline constexpr double kMaxPsnrDb = 150.0;

// A 3-D kd-tree over a point array (nanoflann). The array must outlive the tree.
class PointKdTree {
 public:
  explicit PointKdTree(const std::vector<Eigen::Vector3f>& points);
  ~PointKdTree();
  std::size_t size() const;
  // Nearest point to `q`; returns false on an empty tree. `dist_sq` in m².
  bool Nearest(const Eigen::Vector3f& q, std::uint32_t* index, float* dist_sq) const;
  // k nearest (fewer when the tree is smaller); returns the count written.
  std::size_t Knn(const Eigen::Vector3f& q, std::size_t k, std::uint32_t* indices,
                  float* dists_sq) const;
  // Points within `radius_m` of `q`, including a point at q itself.
  std::size_t CountWithin(const Eigen::Vector3f& q, float radius_m) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Eq. 3.27: vd_p = N_p / (4/3·π·R³) for every point p, N_p counting p itself. Points / m³.
std::vector<double> VolumetricDensity(const PointCloud& cloud, double radius_m);
// Mean of VolumetricDensity (0 for an empty cloud).
double MeanVolumetricDensity(const PointCloud& cloud, double radius_m);

// Eq. 3.29: 10·log10(diag² / d_sym²), d_rms the RMS of nearest-neighbour distances, d_sym the
// larger of both directions, diag the reference's bounding-box diagonal.
double PointToPointPsnrDb(const PointCloud& reference, const PointCloud& test);

// Eq. 3.30–3.31 (the thesis' own metric): per-point densities (Eq. 3.27, radius R); peak = the
// largest k-NN-averaged density of the reference (k = 10); vd_rms over nearest-neighbour pairs,
// symmetric; PSNR = 10·log10(peak² / vd_sym²).
double VolumetricDensityPsnrDb(const PointCloud& reference, const PointCloud& test, double radius_m,
                               int k = 10);

struct MpegPsnrOptions {
  // Peak p in metres; 0 = the largest nearest-neighbour distance within the reference.
  double peak_m = 0.0;
  // Neighbours for normal estimation (PCA) when a cloud carries no normals. Default 12.
  int normal_neighbours = 12;
  Status Validate() const;
};

struct MpegPsnr {
  double peak_m = 0.0;
  double d1_mse = 0.0, d2_mse = 0.0;     // symmetric (worse direction), m²
  double d1_db = 0.0, d2_db = 0.0;       // 10·log10(3·p² / mse)
  double luma_mse = 0.0, luma_db = 0.0;  // BT.709 luma of nearest-neighbour pairs, 0–255 scale
};

// MPEG point-to-point (D1) and point-to-plane (D2) geometry PSNR and luma PSNR, as pc_error
// defines them. In the direction X→Y the error vector of x is projected on the normal of its
// nearest neighbour in Y.
MpegPsnr ComputeMpegPsnr(const PointCloud& reference, const PointCloud& test,
                         const MpegPsnrOptions& options = {});

// Per-point normals by PCA of the k nearest neighbours (unit, sign not oriented).
std::vector<Eigen::Vector3f> EstimateNormals(const PointCloud& cloud, int k);

// The points of `cloud` within `max_eccentricity_deg` of the gaze ray.
PointCloud PointsInCone(const PointCloud& cloud, const Gaze& gaze, double max_eccentricity_deg);

// Eccentricity-weighted D1: each point's squared error weighted by MAR0 / MAR(E), its acuity
// relative to the fovea's, so that losses the eye cannot see count less. Symmetric, same peak
// rule as ComputeMpegPsnr.
double EccentricityWeightedD1PsnrDb(const PointCloud& reference, const PointCloud& test,
                                    const Gaze& gaze, const AcuityModel& acuity,
                                    const MpegPsnrOptions& options = {});

// Everything bench/ reports for one (reference, test) pair.
struct QualityReport {
  double point_to_point_db = 0.0;
  double vd_psnr_db = 0.0;
  MpegPsnr mpeg;
  double weighted_d1_db = 0.0;
  // The same over the fovea cone only (nullopt when either cloud has no point there).
  std::optional<double> foveal_point_to_point_db, foveal_vd_psnr_db;
  std::optional<MpegPsnr> foveal_mpeg;
  double mean_density_reference = 0.0, mean_density_test = 0.0;  // points / m³, radius R
};

struct QualityOptions {
  double density_radius_m = 0.01;  // R: the thesis uses the mean voxel size across regions
  double fovea_deg = kFoveaBoundDeg;
  AcuityModel acuity;
  MpegPsnrOptions mpeg;
  Status Validate() const;
};

QualityReport CompareClouds(const PointCloud& reference, const PointCloud& test, const Gaze& gaze,
                            const QualityOptions& options);

}  // namespace fr::foveation
