// FernKeyframes: a small database of keyframes, each remembered by a randomised-fern code of its
// image and the pose it was tracked at, to find where a camera that lost track is looking
// (Glocker, Shotton, Criminisi & Izadi, "Real-time RGB-D camera relocalization via randomized
// ferns for keyframe encoding", TVCG 2015; ElasticFusion's relocaliser).
//
// A frame is shrunk to a thumbnail (80x60, colour by area averaging, depth by the nearest pixel).
// Each of F ferns is a fixed random pixel of the thumbnail with four random thresholds, one per
// channel (R, G, B in [0, 255], depth in [min_depth_m, max_depth_m]); its code is the 4-bit word
// of the four comparisons "channel >= threshold" (no depth compares as below every threshold).
// Two frames' dissimilarity is the fraction of ferns whose codes differ (the block-Hamming
// distance):
//     BlockHD(A, B) = (1 / F) · Σ_k [a_k ≠ b_k]   ∈ [0, 1].
// A tracked frame becomes a keyframe when it differs from every stored keyframe by more than
// `new_keyframe_dissimilarity` (a view not yet remembered); a lost frame asks for the keyframe
// nearest to it and, when that is closer than `max_match_dissimilarity`, the caller tries to track
// it from the keyframe's pose. The ferns' pixels and thresholds come from a fixed seed, so the
// codes, and so the keyframes chosen, are the same on every run.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "core/status.h"

namespace fr::recon {

struct FernOptions {
  int ferns = 500;  // Glocker et al. and ElasticFusion: 500 ferns on an 80x60 thumbnail
  int thumbnail_width = 80, thumbnail_height = 60;
  float min_depth_m = 0.8f, max_depth_m = 4.0f;  // the range the depth thresholds are drawn in
  // ElasticFusion's keyframe threshold (fernThresh): a view this different from every keyframe is
  // remembered.
  float new_keyframe_dissimilarity = 0.3095f;
  // A lost frame is tried from the nearest keyframe's pose only if it is at least this similar.
  float max_match_dissimilarity = 0.5f;
  std::size_t max_keyframes = 10000;  // 10000 x (500 bytes + a pose): about 5 MB at the most
  std::uint64_t seed = 0x7e12f3a9u;
  Status Validate() const;
};

// One frame's fern code: a 4-bit word per fern, one per byte.
using FernCode = std::vector<std::uint8_t>;

struct KeyframeMatch {
  std::size_t keyframe = 0;
  Eigen::Isometry3f T_world_camera = Eigen::Isometry3f::Identity();
  float dissimilarity = 1.0f;
};

class FernKeyframes {
 public:
  explicit FernKeyframes(const FernOptions& options = {});

  // `rgb` CV_8UC3 and `depth_m` CV_32FC1 (0 = none), of the same size.
  FernCode Encode(const cv::Mat& rgb, const cv::Mat& depth_m) const;
  // BlockHD of two codes of this database's ferns.
  static float Dissimilarity(const FernCode& a, const FernCode& b);

  // Stores the frame as a keyframe when it differs from every stored one by more than
  // new_keyframe_dissimilarity and there is room; returns whether it did.
  bool AddIfNovel(const FernCode& code, const Eigen::Isometry3f& T_world_camera);
  // The keyframe nearest to `code` when one is closer than max_match_dissimilarity (the earliest
  // of equally near ones).
  std::optional<KeyframeMatch> Nearest(const FernCode& code) const;

  std::size_t size() const { return poses_.size(); }
  const FernOptions& options() const { return options_; }

 private:
  float NearestDissimilarity(const FernCode& code, std::size_t* index) const;

  struct Fern {
    int pixel;            // index into the thumbnail, row-major
    std::uint8_t rgb[3];  // thresholds
    float depth_m;
  };
  FernOptions options_;
  std::vector<Fern> ferns_;
  std::vector<FernCode> codes_;
  std::vector<Eigen::Isometry3f> poses_;
};

}  // namespace fr::recon
