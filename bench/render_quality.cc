#include "bench/render_quality.h"

#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>
#include <opencv2/quality/qualityssim.hpp>

#include "core/visual_field.h"

namespace fr::bench {

std::vector<FieldBand> FieldBands() {
  const double b[] = {0.0,
                      kFoveaBoundDeg,
                      kParafoveaBoundDeg,
                      kPerifoveaBoundDeg,
                      kNearPeripheralBoundDeg,
                      kMidPeripheralBoundDeg};
  std::vector<FieldBand> out = {{"fovea", 0.0, kFoveaBoundDeg}};
  for (int i = 1; i + 1 < 6; ++i) {
    out.push_back(
        {std::to_string(static_cast<int>(b[i])) + "-" + std::to_string(static_cast<int>(b[i + 1])),
         b[i], b[i + 1]});
  }
  out.push_back({std::to_string(static_cast<int>(kMidPeripheralBoundDeg)) + "+",
                 kMidPeripheralBoundDeg, 180.0});
  out.push_back({"view", 0.0, 180.0});
  return out;
}

std::vector<BandQuality> CompareWithTruth(const TruthImage& truth, const RenderedView& view,
                                          const cv::Mat& eccentricity_deg,
                                          const std::vector<FieldBand>& bands,
                                          const TruthComparisonOptions& o) {
  // SSIM compares the truth's pixels only: where the truth shows nothing, it takes the render's
  // pixels (what is drawn there is spill, counted apart), so a window at the truth's edge is not
  // marked down for it. Then both as luminance.
  const cv::Mat no_truth = truth.depth_m == 0;
  cv::Mat truth_rgb = truth.rgb.clone();
  view.rgb.copyTo(truth_rgb, no_truth);
  // Spill where the truth shows nothing counts only beyond a pixel from any truth pixel: the
  // depth mesh is cut between the two sides of a depth step, which leaves a seam a pixel wide
  // that the surfaces on either side do cover.
  cv::Mat truth_near;
  cv::dilate(~no_truth, truth_near, cv::Mat::ones(3, 3, CV_8U));
  cv::Mat truth_grey, view_grey, ssim_map;
  cv::cvtColor(truth_rgb, truth_grey, cv::COLOR_RGB2GRAY);
  cv::cvtColor(view.rgb, view_grey, cv::COLOR_RGB2GRAY);
  cv::quality::QualitySSIM::compute(truth_grey, view_grey, ssim_map);
  ssim_map.convertTo(ssim_map, CV_32F);

  struct Sums {
    std::size_t truth = 0, crack = 0, spill = 0;
    double squared_error = 0, ssim = 0;
  };
  std::vector<Sums> sums(bands.size());
  for (int v = 0; v < truth.depth_m.rows; ++v) {
    const float* zt = truth.depth_m.ptr<float>(v);
    const float* zr = view.depth_m.ptr<float>(v);
    const float* ecc = eccentricity_deg.ptr<float>(v);
    const float* ssim = ssim_map.ptr<float>(v);
    const cv::Vec3b* ct = truth_rgb.ptr<cv::Vec3b>(v);
    const cv::Vec3b* cr = view.rgb.ptr<cv::Vec3b>(v);
    const std::uint8_t* near = truth_near.ptr<std::uint8_t>(v);
    for (int u = 0; u < truth.depth_m.cols; ++u) {
      const bool has_truth = zt[u] > 0.0f, has_view = zr[u] > 0.0f;
      if (!has_truth && !has_view) continue;
      const double tol =
          has_truth ? o.depth_relative_tolerance * zt[u] + o.depth_absolute_tolerance_m : 0.0;
      const bool crack = has_truth && (!has_view || zr[u] > zt[u] + tol);
      const bool spill = has_view && (has_truth ? zr[u] < zt[u] - tol : near[u] == 0);
      double se = 0;
      for (int ch = 0; ch < 3; ++ch) {
        const double d = static_cast<double>(ct[u][ch]) - cr[u][ch];
        se += d * d;
      }
      for (std::size_t b = 0; b < bands.size(); ++b) {
        if (ecc[u] < bands[b].lo_deg || ecc[u] >= bands[b].hi_deg) continue;
        Sums& s = sums[b];
        s.spill += spill;
        if (!has_truth) continue;
        ++s.truth;
        s.crack += crack;
        s.squared_error += se;
        s.ssim += ssim[u];
      }
    }
  }
  std::vector<BandQuality> out;
  for (std::size_t b = 0; b < bands.size(); ++b) {
    const Sums& s = sums[b];
    BandQuality q;
    q.band = bands[b];
    q.truth_px = s.truth, q.crack_px = s.crack, q.spill_px = s.spill;
    if (s.truth > 0) {
      q.crack_fraction = static_cast<double>(s.crack) / s.truth;
      q.spill_fraction = static_cast<double>(s.spill) / s.truth;
      const double mse = s.squared_error / (3.0 * s.truth);
      q.psnr_db = mse > 0 ? 10.0 * std::log10(255.0 * 255.0 / mse)
                          : std::numeric_limits<double>::infinity();
      q.ssim = s.ssim / s.truth;
    }
    out.push_back(q);
  }
  return out;
}

}  // namespace fr::bench
