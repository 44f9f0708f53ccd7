// FrameToModelTracker: the camera pose of a new frame by minimising
//     E = Σ ρ(r_icp / σ_icp) + w_rgb · Σ ρ(r_rgb / σ_rgb)
// E_icp is point-to-plane ICP of the frame's vertices against the map's predicted vertex/normal
// maps (projective association), E_rgb the photometric error of the frame's intensities against
// the map's predicted intensity image. Gauss–Newton on se(3) with a left-multiplied increment,
// coarse to fine over the frame pyramid, Huber-weighted, both cores.
//
// Residual scales: each term is divided by its noise scale (and its Huber threshold is that
// scale) before w_rgb applies, so that w_rgb = 1 would be the maximum-likelihood weighting of two
// independent noisy measurements; 0.3 measured better on every row with exact poses (a
// photometric residual is neither independent of its neighbours' nor free of bias: shading,
// exposure, the map's averaged colours). The scales are measured, not set: each Gauss–Newton pass
// weighs with the scales the pass before it measured (σ = √(π/2) · mean |r| over the terms it
// used; the previous trusted frame's last pass for a frame's first; icp_sigma_m / rgb_sigma for
// the first frame's). A sequence whose colour agrees poorly with its map (misregistered sensors,
// changing exposure, a renderer's shading) so weighs its colour less by itself, and a pass far
// from the solution accepts the larger residuals it has. Against fixed scales (1 cm, 0.05) with
// w_rgb = 0.1, the previous default, this measured better on every row of the table and against
// both 7-Scenes references (docs/reconstruction.md, "Measured residual scales").
//
// Health check: a frame is "lost" when, at the finest level, too few of its valid pixels find
// an ICP inlier, the normal equations are ill-conditioned (some motion is not observed), or the
// estimate jumps further than a camera can move between frames; the caller then does not fuse
// it and falls back to its motion model.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "core/parallel_executor.h"
#include "core/status.h"
#include "remote_server/reconstruction/frame_pyramid.h"
#include "remote_server/reconstruction/surfel_map.h"

namespace fr::recon {

// The M-estimator that weighs each residual r of scale sigma (IRLS weight w(r)):
//   huber:  w = 1 if |r| <= sigma, else sigma / |r|      (influence bounded, never zero)
//   cauchy: w = 1 / (1 + (r / c)^2),   c = 2.3849 sigma  (redescending: influence -> 0)
//   tukey:  w = (1 - (r / c)^2)^2 for |r| < c, else 0, c = 4.6851 sigma
// (c: the constants of 95 % efficiency under Gaussian noise.) A redescending loss lets points
// that belong to nothing in the map (a moving object, a surface not yet fused) stop pulling.
enum class RobustLoss { kHuber, kCauchy, kTukey };
StatusOr<RobustLoss> RobustLossFromString(const std::string& s);  // "huber" | "cauchy" | "tukey"
float RobustWeight(RobustLoss loss, float r, float sigma);

struct TrackerOptions {
  // Per pyramid level, finest first, the most Gauss-Newton passes; a level stops earlier when a
  // step is shorter than convergence_step. Fixed small counts (1/2/2/4) were as accurate at 30 Hz
  // but left a fast camera unconverged (the noisy room at ten times its speed diverged to 77 cm):
  // iterated to convergence, with ElasticFusion's 10/5/4 as caps and 8 on the 80x60 level, it
  // tracks to 0.5 cm there for 10-40 % more pixel work at 30 Hz (docs/reconstruction.md,
  // "Iterated to convergence").
  std::vector<int> iterations = {10, 5, 4, 8};
  float rgb_weight = 0.3f;
  bool use_rgb = true;
  RobustLoss loss = RobustLoss::kHuber;
  float icp_sigma_m = 0.01f;
  float rgb_sigma = 0.05f;
  float max_distance_m = 0.1f;  // ICP association gate
  float max_normal_deg = 30.0f;
  float min_gradient = 0.01f;  // photometric term only where the model image has texture
  float min_inlier_fraction = 0.25f;
  // Healthy frames measured 3.6e-4 at the least (docs/reconstruction.md, health check); a flat
  // untextured wall is many orders below.
  float min_conditioning = 1e-5f;
  float max_translation_m = 0.30f;  // per frame
  float max_rotation_deg = 30.0f;
  // Stop a level when the increment's norm falls below this: 0.5 mm / 0.5 mrad (1e-3 measured
  // coarser at ten times the room's speed, 0.92 against 0.53 cm).
  double convergence_step = 5e-4;
  // Scale the residuals by the scales the previous pass measured (icp_sigma_m / rgb_sigma
  // then only seed the first frame's first pass); false: always by icp_sigma_m / rgb_sigma.
  bool measure_scales = true;
  Status Validate() const;
};

// The noise scales the two terms' residuals are divided by: ICP in metres, photometric in
// intensity units (0..1).
struct ResidualScales {
  float icp_m = 0.01f;
  float rgb = 0.05f;
};

struct TrackResult {
  Eigen::Isometry3f T_world_camera = Eigen::Isometry3f::Identity();
  bool ok = false;
  std::string reason;  // why the frame is lost
  float inlier_fraction = 0.0f;
  float icp_rmse_m = 0.0f;
  // Conditioning of the finest level's normal equations: the smallest eigenvalue of the
  // (translation-in-metres, rotation-in-radians) Gauss-Newton matrix over its largest. Near zero,
  // some motion is not observed (a flat untextured wall slides); the estimate is then not trusted.
  float conditioning = 0.0f;
  int iterations = 0;
  // The residual scales the finest level's last pass measured (σ = 1.2533 mean |r|); 0 when
  // too few terms were seen.
  float icp_sigma_m = 0.0f;
  float rgb_sigma = 0.0f;
};

// The nearest rotation (through a unit quaternion). Chained float products drift from
// orthonormal by ~1e-6 per frame, and Isometry3f::inverse() assumes an orthonormal rotation: the
// map fused at such a pose is skewed, and the skew compounded about threefold per frame on the
// synthetic room until tracking was lost (tests/reconstruction: tracking from identity).
Eigen::Isometry3f Orthonormalized(const Eigen::Isometry3f& T);

class FrameToModelTracker {
 public:
  explicit FrameToModelTracker(const TrackerOptions& options = {},
                               ParallelExecutor* pool = nullptr);

  // `model` was predicted at `T_world_model`; `initial` is the first guess of the frame's pose.
  TrackResult Track(const FramePyramid& frame, const ModelPrediction& model,
                    const Eigen::Isometry3f& T_world_model, const Eigen::Isometry3f& initial);

  const TrackerOptions& options() const { return options_; }

 private:
  bool measure_scales() const { return options_.measure_scales; }
  TrackerOptions options_;
  ResidualScales last_scales_{options_.icp_sigma_m, options_.rgb_sigma};
  ParallelExecutor* pool_;
};

}  // namespace fr::recon
