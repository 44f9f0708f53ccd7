// A rendered view against its truth (render_truth.h), per part of the visual field: the fovea,
// each band of the thesis' partition (core/visual_field.h) and the whole view.
//
//  * crack pixels: pixels the truth covers that the render leaves as background or fills with a
//    surface farther than the truth's (a crack shows what lies behind it);
//  * spill pixels: pixels the render covers in front of the truth's surface, or where the truth
//    shows nothing for more than a pixel around (splats reaching past a silhouette);
//  * PSNR over the truth's pixels (RGB) and SSIM (Wang et al. 2004, OpenCV's quality module:
//    11×11 Gaussian window, σ = 1.5) on luminance, averaged over the truth's pixels; where the
//    truth shows nothing, SSIM's windows see the render's own pixels (spill is counted apart).
// No I/O.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "bench/render_truth.h"

namespace fr::bench {

struct RenderedView {
  cv::Mat rgb;      // CV_8UC3, RGB, top row first
  cv::Mat depth_m;  // CV_32FC1, depth along the eye's axis; 0 = background
};

struct FieldBand {
  std::string name;  // "fovea", "5-8", ..., "60+", "view"
  double lo_deg = 0, hi_deg = 180;
};
// The fovea, each band of core/visual_field.h and the whole view.
std::vector<FieldBand> FieldBands();

struct BandQuality {
  FieldBand band;
  std::size_t truth_px = 0, crack_px = 0, spill_px = 0;
  double crack_fraction = 0;  // crack_px / truth_px (0 when the truth shows nothing)
  double spill_fraction = 0;  // spill_px / truth_px
  double psnr_db = 0;         // +inf for identical pixels
  double ssim = 0;
};

struct TruthComparisonOptions {
  // The render's surface is the truth's when its depth is within rel·z + abs of it.
  double depth_relative_tolerance = 0.03;
  double depth_absolute_tolerance_m = 0.01;
};

// `eccentricity_deg` (CV_32FC1, EccentricityImage) assigns each pixel to its bands.
std::vector<BandQuality> CompareWithTruth(const TruthImage& truth, const RenderedView& view,
                                          const cv::Mat& eccentricity_deg,
                                          const std::vector<FieldBand>& bands,
                                          const TruthComparisonOptions& options = {});

}  // namespace fr::bench
