#include "foveation/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>
#include <nanoflann.hpp>

#include "core/units.h"
#include "core/validate.h"
#include "foveation/gaze_cone_partitioner.h"

namespace fr::foveation {
namespace {

struct PointsAdaptor {
  const std::vector<Eigen::Vector3f>* points;
  std::size_t kdtree_get_point_count() const { return points->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*points)[i][dim]; }
  template <class Bbox>
  bool kdtree_get_bbox(Bbox&) const {
    return false;
  }
};

using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointsAdaptor>,
                                        PointsAdaptor, 3, std::uint32_t>;

// Counts points within a radius without storing them.
class CountResultSet {
 public:
  explicit CountResultSet(float radius_sq) : radius_sq_(radius_sq) {}
  void init() { count_ = 0; }
  std::size_t size() const { return count_; }
  bool full() const { return true; }
  bool addPoint(float dist_sq, std::uint32_t) {
    if (dist_sq <= radius_sq_) ++count_;
    return true;
  }
  float worstDist() const { return radius_sq_; }

 private:
  float radius_sq_;
  std::size_t count_ = 0;
};

double PsnrDb(double peak_sq, double mse) {
  if (!(mse > 0.0)) return kMaxPsnrDb;
  return std::min(kMaxPsnrDb, 10.0 * std::log10(peak_sq / mse));
}

double Luma(const Rgb8& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

struct DirectionalErrors {
  double d1_mse = 0.0, d2_mse = 0.0, luma_mse = 0.0;
};

// Errors of every point of `from` against its nearest neighbour in `to` (whose normals are
// `to_normals`).
DirectionalErrors Directional(const PointCloud& from, const PointCloud& to,
                              const PointKdTree& to_tree,
                              const std::vector<Eigen::Vector3f>& to_normals) {
  DirectionalErrors e;
  if (from.empty() || to.empty()) return e;
  double d1 = 0, d2 = 0, luma = 0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    std::uint32_t j;
    float dsq;
    to_tree.Nearest(from.positions[i], &j, &dsq);
    const Eigen::Vector3f err = from.positions[i] - to.positions[j];
    d1 += err.squaredNorm();
    const double proj = err.dot(to_normals[j]);
    d2 += proj * proj;
    const double dl = Luma(from.colours_rgb[i]) - Luma(to.colours_rgb[j]);
    luma += dl * dl;
  }
  const double n = static_cast<double>(from.size());
  e.d1_mse = d1 / n;
  e.d2_mse = d2 / n;
  e.luma_mse = luma / n;
  return e;
}

double PeakFromReference(const PointCloud& reference, const PointKdTree& tree,
                         const MpegPsnrOptions& options) {
  if (options.peak_m > 0.0) return options.peak_m;
  float worst = 0.0f;
  std::uint32_t idx[2];
  float d2[2];
  for (const auto& p : reference.positions) {
    if (tree.Knn(p, 2, idx, d2) == 2) worst = std::max(worst, d2[1]);
  }
  return std::sqrt(static_cast<double>(worst));
}

}  // namespace

struct PointKdTree::Impl {
  PointsAdaptor adaptor;
  std::unique_ptr<KdTree> tree;
};

PointKdTree::PointKdTree(const std::vector<Eigen::Vector3f>& points) : impl_(new Impl) {
  impl_->adaptor.points = &points;
  if (!points.empty()) {
    impl_->tree =
        std::make_unique<KdTree>(3, impl_->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  }
}

PointKdTree::~PointKdTree() = default;

std::size_t PointKdTree::size() const { return impl_->adaptor.points->size(); }

bool PointKdTree::Nearest(const Eigen::Vector3f& q, std::uint32_t* index, float* dist_sq) const {
  if (!impl_->tree) return false;
  return impl_->tree->knnSearch(q.data(), 1, index, dist_sq) == 1;
}

std::size_t PointKdTree::Knn(const Eigen::Vector3f& q, std::size_t k, std::uint32_t* indices,
                             float* dists_sq) const {
  if (!impl_->tree) return 0;
  return impl_->tree->knnSearch(q.data(), k, indices, dists_sq);
}

std::size_t PointKdTree::CountWithin(const Eigen::Vector3f& q, float radius_m) const {
  if (!impl_->tree) return 0;
  CountResultSet result(radius_m * radius_m);
  impl_->tree->findNeighbors(result, q.data(), nanoflann::SearchParams(32, 0.0f, false));
  return result.size();
}

std::vector<double> VolumetricDensity(const PointCloud& cloud, double radius_m) {
  std::vector<double> out(cloud.size());
  const PointKdTree tree(cloud.positions);
  const double volume = 4.0 / 3.0 * kPi * radius_m * radius_m * radius_m;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    out[i] = tree.CountWithin(cloud.positions[i], static_cast<float>(radius_m)) / volume;
  }
  return out;
}

double MeanVolumetricDensity(const PointCloud& cloud, double radius_m) {
  const auto vd = VolumetricDensity(cloud, radius_m);
  if (vd.empty()) return 0.0;
  double sum = 0;
  for (double v : vd) sum += v;
  return sum / static_cast<double>(vd.size());
}

double PointToPointPsnrDb(const PointCloud& reference, const PointCloud& test) {
  if (reference.empty() || test.empty()) return 0.0;
  const PointKdTree ref_tree(reference.positions), test_tree(test.positions);
  auto rms_sq = [](const PointCloud& from, const PointKdTree& to) {
    double sum = 0;
    for (const auto& p : from.positions) {
      std::uint32_t j;
      float d2;
      to.Nearest(p, &j, &d2);
      sum += d2;
    }
    return sum / static_cast<double>(from.size());
  };
  const double sym = std::max(rms_sq(reference, test_tree), rms_sq(test, ref_tree));
  Eigen::Vector3f lo = reference.positions[0], hi = lo;
  for (const auto& p : reference.positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return PsnrDb((hi - lo).cast<double>().squaredNorm(), sym);
}

double VolumetricDensityPsnrDb(const PointCloud& reference, const PointCloud& test, double radius_m,
                               int k) {
  if (reference.empty() || test.empty()) return 0.0;
  const std::vector<double> vd_ref = VolumetricDensity(reference, radius_m);
  const std::vector<double> vd_test = VolumetricDensity(test, radius_m);
  const PointKdTree ref_tree(reference.positions), test_tree(test.positions);
  // Peak: the largest k-NN average of the reference densities (Eq. 3.30).
  std::vector<std::uint32_t> idx(k);
  std::vector<float> d2(k);
  double peak = 0.0;
  for (const auto& p : reference.positions) {
    const std::size_t got = ref_tree.Knn(p, k, idx.data(), d2.data());
    double sum = 0;
    for (std::size_t i = 0; i < got; ++i) sum += vd_ref[idx[i]];
    peak = std::max(peak, sum / static_cast<double>(std::max<std::size_t>(got, 1)));
  }
  auto rms_sq = [](const PointCloud& from, const std::vector<double>& vd_from,
                   const PointKdTree& to, const std::vector<double>& vd_to) {
    double sum = 0;
    for (std::size_t i = 0; i < from.size(); ++i) {
      std::uint32_t j;
      float dsq;
      to.Nearest(from.positions[i], &j, &dsq);
      const double d = vd_from[i] - vd_to[j];
      sum += d * d;
    }
    return sum / static_cast<double>(from.size());
  };
  const double sym = std::max(rms_sq(reference, vd_ref, test_tree, vd_test),
                              rms_sq(test, vd_test, ref_tree, vd_ref));
  return PsnrDb(peak * peak, sym);
}

std::vector<Eigen::Vector3f> EstimateNormals(const PointCloud& cloud, int k) {
  std::vector<Eigen::Vector3f> normals(cloud.size(), Eigen::Vector3f::UnitZ());
  if (cloud.size() < 3) return normals;
  const PointKdTree tree(cloud.positions);
  std::vector<std::uint32_t> idx(k);
  std::vector<float> d2(k);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::size_t got = tree.Knn(cloud.positions[i], k, idx.data(), d2.data());
    if (got < 3) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < got; ++j) mean += cloud.positions[idx[j]].cast<double>();
    mean /= static_cast<double>(got);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (std::size_t j = 0; j < got; ++j) {
      const Eigen::Vector3d d = cloud.positions[idx[j]].cast<double>() - mean;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
    normals[i] = solver.eigenvectors().col(0).cast<float>().normalized();
  }
  return normals;
}

MpegPsnr ComputeMpegPsnr(const PointCloud& reference, const PointCloud& test,
                         const MpegPsnrOptions& options) {
  MpegPsnr r;
  if (reference.empty() || test.empty()) return r;
  const PointKdTree ref_tree(reference.positions), test_tree(test.positions);
  const std::vector<Eigen::Vector3f> ref_normals =
      reference.has_normals() ? reference.normals
                              : EstimateNormals(reference, options.normal_neighbours);
  const std::vector<Eigen::Vector3f> test_normals =
      test.has_normals() ? test.normals : EstimateNormals(test, options.normal_neighbours);
  const DirectionalErrors a = Directional(test, reference, ref_tree, ref_normals);
  const DirectionalErrors b = Directional(reference, test, test_tree, test_normals);
  r.peak_m = PeakFromReference(reference, ref_tree, options);
  r.d1_mse = std::max(a.d1_mse, b.d1_mse);
  r.d2_mse = std::max(a.d2_mse, b.d2_mse);
  r.luma_mse = std::max(a.luma_mse, b.luma_mse);
  const double p2 = 3.0 * r.peak_m * r.peak_m;
  r.d1_db = PsnrDb(p2, r.d1_mse);
  r.d2_db = PsnrDb(p2, r.d2_mse);
  r.luma_db = PsnrDb(255.0 * 255.0, r.luma_mse);
  return r;
}

PointCloud PointsInCone(const PointCloud& cloud, const Gaze& gaze, double max_eccentricity_deg) {
  std::vector<std::uint8_t> labels;
  GazeConePartitioner().Partition(cloud, gaze, {max_eccentricity_deg}, {}, &labels);
  PointCloud out;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (labels[i] != 0) continue;
    out.positions.push_back(cloud.positions[i]);
    out.colours_rgb.push_back(cloud.colours_rgb[i]);
    if (cloud.has_normals()) out.normals.push_back(cloud.normals[i]);
    if (cloud.has_radii()) out.radii_m.push_back(cloud.radii_m[i]);
  }
  return out;
}

double EccentricityWeightedD1PsnrDb(const PointCloud& reference, const PointCloud& test,
                                    const Gaze& gaze, const AcuityModel& acuity,
                                    const MpegPsnrOptions& options) {
  if (reference.empty() || test.empty()) return 0.0;
  const PointKdTree ref_tree(reference.positions), test_tree(test.positions);
  auto weighted = [&](const PointCloud& from, const PointCloud& to, const PointKdTree& tree) {
    double sum = 0, wsum = 0;
    for (std::size_t i = 0; i < from.size(); ++i) {
      std::uint32_t j;
      float dsq;
      tree.Nearest(from.positions[i], &j, &dsq);
      const double w = acuity.mar0_deg / acuity.MarDeg(EccentricityDeg(gaze, from.positions[i]));
      sum += w * dsq;
      wsum += w;
    }
    (void)to;
    return wsum > 0 ? sum / wsum : 0.0;
  };
  const double mse =
      std::max(weighted(test, reference, ref_tree), weighted(reference, test, test_tree));
  const double peak = PeakFromReference(reference, ref_tree, options);
  return PsnrDb(3.0 * peak * peak, mse);
}

QualityReport CompareClouds(const PointCloud& reference, const PointCloud& test, const Gaze& gaze,
                            const QualityOptions& options) {
  QualityReport r;
  r.point_to_point_db = PointToPointPsnrDb(reference, test);
  r.vd_psnr_db = VolumetricDensityPsnrDb(reference, test, options.density_radius_m);
  r.mpeg = ComputeMpegPsnr(reference, test, options.mpeg);
  r.weighted_d1_db =
      EccentricityWeightedD1PsnrDb(reference, test, gaze, options.acuity, options.mpeg);
  r.mean_density_reference = MeanVolumetricDensity(reference, options.density_radius_m);
  r.mean_density_test = MeanVolumetricDensity(test, options.density_radius_m);
  const PointCloud ref_fovea = PointsInCone(reference, gaze, options.fovea_deg);
  const PointCloud test_fovea = PointsInCone(test, gaze, options.fovea_deg);
  if (!ref_fovea.empty() && !test_fovea.empty()) {
    r.foveal_point_to_point_db = PointToPointPsnrDb(ref_fovea, test_fovea);
    r.foveal_vd_psnr_db = VolumetricDensityPsnrDb(ref_fovea, test_fovea, options.density_radius_m);
    MpegPsnrOptions fovea_mpeg = options.mpeg;
    // The same peak as the whole-cloud figure, so foveal and global dB compare directly.
    fovea_mpeg.peak_m = r.mpeg.peak_m;
    r.foveal_mpeg = ComputeMpegPsnr(ref_fovea, test_fovea, fovea_mpeg);
  }
  return r;
}

Status MpegPsnrOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireNonNegative("mpeg.peak_m (0 = the reference's own)", peak_m));
  return RequireInRange("mpeg.normal_neighbours", normal_neighbours, 3, 256);
}

Status QualityOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequirePositive("quality.density_radius_m", density_radius_m));
  FR_RETURN_IF_ERROR(RequireInRange("quality.fovea_deg", fovea_deg, 0.0, 180.0));
  FR_RETURN_IF_ERROR(acuity.Validate());
  return mpeg.Validate();
}

}  // namespace fr::foveation
