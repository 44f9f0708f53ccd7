#include "remote_server/reconstruction/fern_keyframes.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

#include "core/splitmix64.h"
#include "core/validate.h"

namespace fr::recon {
namespace {

// A uniform draw in [0, 1) from the generator's top 53 bits.
double Unit(SplitMix64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

}  // namespace

FernKeyframes::FernKeyframes(const FernOptions& options) : options_(options) {
  SplitMix64 rng(options_.seed);
  const int pixels = options_.thumbnail_width * options_.thumbnail_height;
  ferns_.resize(static_cast<std::size_t>(std::max(options_.ferns, 0)));
  for (Fern& f : ferns_) {
    f.pixel = static_cast<int>(Unit(rng) * pixels);
    for (std::uint8_t& t : f.rgb) t = static_cast<std::uint8_t>(Unit(rng) * 256.0);
    f.depth_m = static_cast<float>(options_.min_depth_m +
                                   Unit(rng) * (options_.max_depth_m - options_.min_depth_m));
  }
}

FernCode FernKeyframes::Encode(const cv::Mat& rgb, const cv::Mat& depth_m) const {
  const cv::Size thumb(options_.thumbnail_width, options_.thumbnail_height);
  cv::Mat small_rgb, small_depth;
  if (rgb.empty()) {
    small_rgb = cv::Mat(thumb, CV_8UC3, cv::Scalar::all(0));  // a depth-only source
  } else {
    cv::resize(rgb, small_rgb, thumb, 0, 0, cv::INTER_AREA);
  }
  // Nearest, not averaged: an average across a depth edge, or with missing depth, is no depth
  // the sensor saw.
  cv::resize(depth_m, small_depth, thumb, 0, 0, cv::INTER_NEAREST);
  const auto* colour = small_rgb.ptr<cv::Vec3b>(0);
  const float* depth = small_depth.ptr<float>(0);
  FernCode code(ferns_.size());
  for (std::size_t k = 0; k < ferns_.size(); ++k) {
    const Fern& f = ferns_[k];
    const cv::Vec3b& c = colour[f.pixel];
    code[k] = static_cast<std::uint8_t>((c[0] >= f.rgb[0] ? 1 : 0) | (c[1] >= f.rgb[1] ? 2 : 0) |
                                        (c[2] >= f.rgb[2] ? 4 : 0) |
                                        (depth[f.pixel] >= f.depth_m ? 8 : 0));
  }
  return code;
}

float FernKeyframes::Dissimilarity(const FernCode& a, const FernCode& b) {
  if (a.empty() || a.size() != b.size()) return 1.0f;
  std::size_t differ = 0;
  for (std::size_t k = 0; k < a.size(); ++k) differ += a[k] != b[k] ? 1 : 0;
  return static_cast<float>(differ) / static_cast<float>(a.size());
}

float FernKeyframes::NearestDissimilarity(const FernCode& code, std::size_t* index) const {
  float best = 1.0f;
  *index = 0;
  for (std::size_t i = 0; i < codes_.size(); ++i) {
    const float d = Dissimilarity(code, codes_[i]);
    if (d < best) best = d, *index = i;
  }
  return best;
}

bool FernKeyframes::AddIfNovel(const FernCode& code, const Eigen::Isometry3f& T_world_camera) {
  if (code.size() != ferns_.size() || poses_.size() >= options_.max_keyframes) return false;
  std::size_t nearest = 0;
  if (!codes_.empty() &&
      NearestDissimilarity(code, &nearest) <= options_.new_keyframe_dissimilarity) {
    return false;
  }
  codes_.push_back(code);
  poses_.push_back(T_world_camera);
  return true;
}

std::optional<KeyframeMatch> FernKeyframes::Nearest(const FernCode& code) const {
  if (codes_.empty()) return std::nullopt;
  std::size_t index = 0;
  const float d = NearestDissimilarity(code, &index);
  if (d >= options_.max_match_dissimilarity) return std::nullopt;
  return KeyframeMatch{index, poses_[index], d};
}

Status FernOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireInRange("relocalisation.ferns", ferns, 1, 100000));
  FR_RETURN_IF_ERROR(RequireInRange("relocalisation.thumbnail_width", thumbnail_width, 1, 4096));
  FR_RETURN_IF_ERROR(RequireInRange("relocalisation.thumbnail_height", thumbnail_height, 1, 4096));
  FR_RETURN_IF_ERROR(RequirePositive("relocalisation.min_depth_m", min_depth_m));
  if (!(max_depth_m > min_depth_m)) {
    return InvalidArgumentError("relocalisation.max_depth_m: must exceed min_depth_m");
  }
  FR_RETURN_IF_ERROR(RequireInRange("relocalisation.new_keyframe_dissimilarity",
                                    new_keyframe_dissimilarity, 0.0, 1.0));
  return RequireInRange("relocalisation.max_match_dissimilarity", max_match_dissimilarity, 0.0,
                        1.0);
}

}  // namespace fr::recon
