#include "remote_server/reconstruction/frame_to_model_tracker.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "core/camera_geometry.h"
#include "core/hot_path_math.h"
#include "core/units.h"
#include "core/validate.h"

namespace fr::recon {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// One image row's normal equations in float, [H | g] for the full 6×6: every term is six rows
// of eight lanes, which the compiler vectorises, and the sums stay in a small local block.
// Adding each term into the double 6×6 directly went through memory per element (27 loads and
// stores per term: the stores were 20 % of the pixel loop in perf). A row has at most a few
// thousand terms, so float's rounding (about 1e-7 per term, growing as √n) stays far below the
// Gauss–Newton step's own precision; the rows are summed in double.
struct RowSums {
  alignas(32) float a[6][8];  // a[i][j] = Σ w J_i J_j (j < 6); a[i][6] = Σ w r J_i; a[i][7] = 0
  RowSums() { Clear(); }
  void Clear() {
    for (auto& row : a)
      for (float& x : row) x = 0.0f;
  }
  void Add(const Eigen::Matrix<float, 6, 1>& J, float r, float weight) {
    alignas(32) const float jr[8] = {J[0], J[1], J[2], J[3], J[4], J[5], r, 0.0f};
    for (int i = 0; i < 6; ++i) {
      const float wi = weight * J[i];
      for (int j = 0; j < 8; ++j) a[i][j] += wi * jr[j];
    }
  }
};

struct Accumulator {
  Mat6 H = Mat6::Zero();  // upper triangle
  Vec6 g = Vec6::Zero();
  double icp_sq = 0.0;
  double icp_abs = 0.0, rgb_abs = 0.0;  // Σ |r| of the ICP inliers and of the photometric terms
  std::size_t icp_inliers = 0, valid = 0, rgb_terms = 0;
  void AddRow(const RowSums& row) {
    for (int j = 0; j < 6; ++j) {
      for (int i = 0; i <= j; ++i) H(i, j) += row.a[i][j];
      g[j] += row.a[j][6];
    }
  }
  void Merge(const Accumulator& o) {
    H += o.H;
    g += o.g;
    icp_sq += o.icp_sq;
    icp_abs += o.icp_abs;
    rgb_abs += o.rgb_abs;
    rgb_terms += o.rgb_terms;
    icp_inliers += o.icp_inliers;
    valid += o.valid;
  }
};

// Bilinear interpolation at one point of several images of the same size: the weights and the
// offsets are computed once for the intensity and its two gradients (a function called per
// image was 10.6 % of BM_Track in perf).
struct BilinearAt {
  BilinearAt(float x, float y) : x0(static_cast<int>(x)), y0(static_cast<int>(y)) {
    const float ax = x - x0, ay = y - y0;
    w00 = (1 - ax) * (1 - ay), w01 = ax * (1 - ay), w10 = (1 - ax) * ay, w11 = ax * ay;
  }
  float operator()(const cv::Mat& img) const {
    const float* r0 = img.ptr<float>(y0);
    const float* r1 = img.ptr<float>(y0 + 1);
    return w00 * r0[x0] + w01 * r0[x0 + 1] + w10 * r1[x0] + w11 * r1[x0 + 1];
  }
  int x0, y0;
  float w00, w01, w10, w11;
};

// RobustWeight, inlined into the pixel loop (an out-of-line call: 2.4 % of BM_Track in perf).
inline float Weight(RobustLoss loss, float r, float sigma) {
  const float a = std::fabs(r);
  switch (loss) {
    case RobustLoss::kHuber:
      return a <= sigma ? 1.0f : sigma / a;
    case RobustLoss::kCauchy: {
      const float x = r / (2.3849f * sigma);
      return 1.0f / (1.0f + x * x);
    }
    case RobustLoss::kTukey: {
      const float x = r / (4.6851f * sigma);
      if (std::fabs(x) >= 1.0f) return 0.0f;
      const float y = 1.0f - x * x;
      return y * y;
    }
  }
  return 1.0f;
}

// Row chunks per Gauss-Newton pass, pulled by free workers; the partial sums are merged in chunk
// order, so an estimate does not depend on how many cores ran it.
constexpr std::size_t kRowChunks = 16;

// Exponential map used as the retraction: rotation from the axis-angle part, translation
// added directly (consistent with the Jacobian [I, -[p]x] at the identity).
Eigen::Isometry3f Increment(const Vec6& x) {
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  const Eigen::Vector3f w = x.tail<3>().cast<float>();
  const float angle = w.norm();
  if (angle > 1e-12f) T.linear() = Eigen::AngleAxisf(angle, w / angle).toRotationMatrix();
  T.translation() = x.head<3>().cast<float>();
  return T;
}

struct ModelLevel {
  CameraIntrinsics k;
  cv::Mat intensity, grad_x, grad_y, valid;  // valid: CV_8U, model vertex present
};

std::vector<ModelLevel> ModelIntensityPyramid(const ModelPrediction& m, int levels) {
  std::vector<ModelLevel> out(levels);
  cv::Mat valid = m.index >= 0;
  cv::Mat intensity = m.intensity;
  CameraIntrinsics k = m.intrinsics;
  for (int l = 0; l < levels; ++l) {
    if (l > 0) {
      cv::Mat half, half_valid;
      cv::resize(intensity, half, cv::Size(intensity.cols / 2, intensity.rows / 2), 0, 0,
                 cv::INTER_AREA);
      cv::resize(valid, half_valid, half.size(), 0, 0, cv::INTER_AREA);
      intensity = half;
      valid = half_valid == 255;  // every contributing pixel valid
      k = HalveIntrinsics(k);
    }
    out[l].k = k;
    out[l].intensity = intensity;
    ComputeGradients(intensity, &out[l].grad_x, &out[l].grad_y);
    cv::erode(valid, out[l].valid,
              cv::Mat());  // gradients across the model's border are not texture
  }
  return out;
}

// σ of zero-mean Gaussian residuals from their mean absolute value, σ = √(π/2) E|r|: less
// swayed than the RMS by the few large residuals the gates let through.
float MeanAbsToSigma(double sum_abs, std::size_t n) {
  return 1.2533141f * static_cast<float>(sum_abs / static_cast<double>(n));
}

// The scales one pass's residuals show, for the next pass; a term with too few residuals to say
// keeps its scale. The floors keep exact (synthetic) depth or colour from weighing one term
// without bound: 0.5 mm is below any depth sensor's noise at its nearest range, 0.005 below an
// 8-bit camera's quantisation and noise.
ResidualScales MeasuredScales(const Accumulator& a, ResidualScales previous) {
  constexpr std::size_t kMinTerms = 100;
  if (a.icp_inliers >= kMinTerms) {
    previous.icp_m = std::max(MeanAbsToSigma(a.icp_abs, a.icp_inliers), 5e-4f);
  }
  if (a.rgb_terms >= kMinTerms)
    previous.rgb = std::max(MeanAbsToSigma(a.rgb_abs, a.rgb_terms), 5e-3f);
  return previous;
}

}  // namespace

StatusOr<RobustLoss> RobustLossFromString(const std::string& s) {
  if (s == "huber") return RobustLoss::kHuber;
  if (s == "cauchy") return RobustLoss::kCauchy;
  if (s == "tukey") return RobustLoss::kTukey;
  return InvalidArgumentError("robust loss '" + s + "': expected 'huber', 'cauchy' or 'tukey'");
}

float RobustWeight(RobustLoss loss, float r, float sigma) { return Weight(loss, r, sigma); }

Eigen::Isometry3f Orthonormalized(const Eigen::Isometry3f& T) {
  Eigen::Isometry3f out = T;
  out.linear() = Eigen::Quaternionf(T.linear()).normalized().toRotationMatrix();
  return out;
}

FrameToModelTracker::FrameToModelTracker(const TrackerOptions& options, ParallelExecutor* pool)
    : options_(options), pool_(pool) {}

TrackResult FrameToModelTracker::Track(const FramePyramid& frame, const ModelPrediction& model,
                                       const Eigen::Isometry3f& T_wm,
                                       const Eigen::Isometry3f& initial) {
  TrackResult result;
  const int levels = std::min<int>(static_cast<int>(frame.levels.size()),
                                   static_cast<int>(options_.iterations.size()));
  const std::vector<ModelLevel> model_levels = ModelIntensityPyramid(model, levels);
  const CameraIntrinsics& mk = model.intrinsics;
  const PinholeProjection model_camera(mk);
  const float cos_normal = std::cos(DegToRad(options_.max_normal_deg));
  // The residual scales this pass weighs with: the last pass's measured ones (the previous
  // frame's final pass for the first), or the fixed ones.
  ResidualScales scales =
      measure_scales() ? last_scales_ : ResidualScales{options_.icp_sigma_m, options_.rgb_sigma};
  // T_rel maps the frame's camera into the model's camera.
  Eigen::Isometry3f T_rel = T_wm.inverse() * initial;
  Accumulator last;
  for (int level = levels - 1; level >= 0; --level) {
    const PyramidLevel& f = frame.levels[level];
    const ModelLevel& ml = model_levels[level];
    const PinholeProjection level_camera(ml.k);
    const float lfx = level_camera.fx, lfy = level_camera.fy;
    // Coarse levels accept larger residuals: the first guess may be centimetres off.
    const float gate = options_.max_distance_m * (level == 0 ? 1.0f : 1.5f);
    for (int it = 0; it < options_.iterations[level]; ++it) {
      std::vector<Accumulator> acc(kRowChunks);
      const float icp_sigma = scales.icp_m, rgb_sigma = scales.rgb;
      const float inv_icp_sigma2 = 1.0f / (icp_sigma * icp_sigma);
      const float rgb_scale = options_.rgb_weight / (rgb_sigma * rgb_sigma);
      const Eigen::Matrix3f R = T_rel.linear();
      const Eigen::Vector3f t = T_rel.translation();
      const auto body = [&](std::size_t chunk, std::size_t begin, std::size_t end) {
        // Copies on the worker's stack: the stores into the accumulator cannot alias them, so
        // the intrinsics stay in registers (BM_Track).
        const PinholeProjection model_cam = model_camera, level_cam = level_camera;
        Accumulator& a = acc[chunk];
        RowSums row;
        for (int v = static_cast<int>(begin); v < static_cast<int>(end); ++v) {
          const cv::Vec3f* vert = f.vertex.ptr<cv::Vec3f>(v);
          const cv::Vec3f* norm = f.normal.ptr<cv::Vec3f>(v);
          const float* inten = f.intensity.ptr<float>(v);
          for (int u = 0; u < f.vertex.cols; ++u) {
            if (vert[u][2] <= 0.0f) continue;
            ++a.valid;
            const Eigen::Vector3f p = Rotate(R, vert[u][0], vert[u][1], vert[u][2]) + t;
            if (p.z() <= 0.0f) continue;
            const float iz = 1.0f / p.z();
            // ICP: projective association in the full-resolution model maps.
            const Eigen::Vector2f model_px = model_cam.Project(p, iz);
            const int mu = cvRound(model_px.x());
            const int mv = cvRound(model_px.y());
            if (mu >= 0 && mv >= 0 && mu < mk.width && mv < mk.height && norm[u][2] != 0.0f) {
              const cv::Vec3f& qv = model.vertex.at<cv::Vec3f>(mv, mu);
              const cv::Vec3f& qn = model.normal.at<cv::Vec3f>(mv, mu);
              if (qv[2] > 0.0f) {
                const Eigen::Vector3f q(qv[0], qv[1], qv[2]), n(qn[0], qn[1], qn[2]);
                const Eigen::Vector3f np = Rotate(R, norm[u][0], norm[u][1], norm[u][2]);
                if ((p - q).norm() < gate && np.dot(n) > cos_normal) {
                  const float r = n.dot(p - q);
                  Eigen::Matrix<float, 6, 1> J;
                  J.head<3>() = n;
                  J.tail<3>() = p.cross(n);
                  row.Add(J, r, Weight(options_.loss, r, icp_sigma) * inv_icp_sigma2);
                  a.icp_sq += r * r;
                  a.icp_abs += std::fabs(r);
                  ++a.icp_inliers;
                }
              }
            }
            if (!options_.use_rgb || options_.rgb_weight <= 0.0f) continue;
            // Photometric: the frame's intensity against the model's at the projected point.
            const Eigen::Vector2f level_px = level_cam.Project(p, iz);
            const float x = level_px.x(), y = level_px.y();
            if (x < 1.0f || y < 1.0f || x >= ml.intensity.cols - 2 || y >= ml.intensity.rows - 2)
              continue;
            const int xi = static_cast<int>(x + 0.5f), yi = static_cast<int>(y + 0.5f);
            if (!ml.valid.at<std::uint8_t>(yi, xi)) continue;
            const BilinearAt at(x, y);
            const float gx = at(ml.grad_x), gy = at(ml.grad_y);
            if (gx * gx + gy * gy < options_.min_gradient * options_.min_gradient) continue;
            const float r = at(ml.intensity) - inten[u];
            // d(intensity)/d(p) = grad · dπ/dp; then dp/dξ = [I, -[p]x].
            const Eigen::Vector3f dIdp(gx * lfx * iz, gy * lfy * iz,
                                       -(gx * lfx * p.x() + gy * lfy * p.y()) * iz * iz);
            Eigen::Matrix<float, 6, 1> J;
            J.head<3>() = dIdp;
            J.tail<3>() = p.cross(dIdp);
            row.Add(J, r, Weight(options_.loss, r, rgb_sigma) * rgb_scale);
            a.rgb_abs += std::fabs(r);
            ++a.rgb_terms;
          }
          a.AddRow(row);
          row.Clear();
        }
      };
      const auto rows = static_cast<std::size_t>(f.vertex.rows);
      if (pool_ != nullptr) {
        pool_->RunChunks(rows, kRowChunks, body);
      } else {
        for (std::size_t c = 0; c < kRowChunks; ++c)
          body(c, rows * c / kRowChunks, rows * (c + 1) / kRowChunks);
      }
      Accumulator total;
      for (const auto& a : acc) total.Merge(a);
      last = total;
      if (measure_scales()) scales = MeasuredScales(total, scales);
      ++result.iterations;
      if (total.icp_inliers < 6) break;
      const Mat6 H = total.H.selfadjointView<Eigen::Upper>();
      const Vec6 dx = H.ldlt().solve(-total.g);
      if (!dx.allFinite()) break;
      T_rel = Orthonormalized(Increment(dx) * T_rel);
      if (dx.norm() < options_.convergence_step) break;
    }
  }

  result.T_world_camera = Orthonormalized(T_wm * T_rel);
  result.icp_sigma_m = last.icp_inliers > 0 ? MeanAbsToSigma(last.icp_abs, last.icp_inliers) : 0.0f;
  result.rgb_sigma = last.rgb_terms > 0 ? MeanAbsToSigma(last.rgb_abs, last.rgb_terms) : 0.0f;
  result.inlier_fraction =
      last.valid > 0 ? static_cast<float>(last.icp_inliers) / last.valid : 0.0f;
  result.icp_rmse_m =
      last.icp_inliers > 0 ? static_cast<float>(std::sqrt(last.icp_sq / last.icp_inliers)) : 0.0f;
  if (last.icp_inliers >= 6) {
    const Mat6 H = last.H.selfadjointView<Eigen::Upper>();
    const Eigen::SelfAdjointEigenSolver<Mat6> eigen(H, Eigen::EigenvaluesOnly);
    const Vec6& ev = eigen.eigenvalues();  // ascending
    if (ev(5) > 0.0) result.conditioning = static_cast<float>(std::max(ev(0), 0.0) / ev(5));
  }
  const Eigen::Isometry3f motion = initial.inverse() * result.T_world_camera;
  const float rotation_deg = RadToDeg(Eigen::AngleAxisf(motion.linear()).angle());
  if (!result.T_world_camera.matrix().allFinite()) {
    result.reason = "the solution diverged";
  } else if (result.inlier_fraction < options_.min_inlier_fraction) {
    result.reason = "only " + std::to_string(static_cast<int>(100 * result.inlier_fraction)) +
                    "% of the frame's pixels match the map";
  } else if (result.conditioning < options_.min_conditioning) {
    char ratio[32];
    std::snprintf(ratio, sizeof ratio, "%.2g", result.conditioning);
    result.reason = std::string("the alignment is ill-conditioned (eigenvalue ratio ") + ratio +
                    "): some motion is not observed";
  } else if (motion.translation().norm() > options_.max_translation_m) {
    result.reason = "the estimate jumps " + std::to_string(motion.translation().norm()) + " m";
  } else if (rotation_deg > options_.max_rotation_deg) {
    result.reason = "the estimate turns " + std::to_string(rotation_deg) + " deg";
  } else {
    result.ok = true;
  }
  if (result.ok) last_scales_ = scales;  // the next frame starts from a trusted frame's
  return result;
}

Status TrackerOptions::Validate() const {
  if (iterations.empty() || iterations.size() > 6) {
    return InvalidArgumentError("tracker.iterations: one to six pyramid levels, finest first");
  }
  for (int n : iterations) FR_RETURN_IF_ERROR(RequireInRange("tracker.iterations", n, 1, 100));
  FR_RETURN_IF_ERROR(RequireNonNegative("tracker.rgb_weight", rgb_weight));
  FR_RETURN_IF_ERROR(RequirePositive("tracker.icp_sigma_m", icp_sigma_m));
  FR_RETURN_IF_ERROR(RequirePositive("tracker.rgb_sigma", rgb_sigma));
  FR_RETURN_IF_ERROR(RequirePositive("tracker.max_distance_m", max_distance_m));
  FR_RETURN_IF_ERROR(RequireInRange("tracker.max_normal_deg", max_normal_deg, 0.0, 90.0));
  FR_RETURN_IF_ERROR(RequireNonNegative("tracker.min_gradient", min_gradient));
  FR_RETURN_IF_ERROR(RequireInRange("tracker.min_inlier_fraction", min_inlier_fraction, 0.0, 1.0));
  FR_RETURN_IF_ERROR(RequireInRange("tracker.min_conditioning", min_conditioning, 0.0, 1.0));
  FR_RETURN_IF_ERROR(RequirePositive("tracker.max_translation_m", max_translation_m));
  FR_RETURN_IF_ERROR(RequireInRange("tracker.max_rotation_deg", max_rotation_deg, 0.0, 180.0));
  return RequireNonNegative("tracker.convergence_step", convergence_step);
}

}  // namespace fr::recon
