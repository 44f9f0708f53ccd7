// Helpers shared by the dataset readers: image loading with format checks, pose and timestamp
// text files, intrinsics resolution. Every error names the file (and line) at fault.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "core/camera_intrinsics.h"
#include "core/status.h"
#include "remote_server/sources/source_options.h"

namespace fr::dataset_io {

// Loads a 16-bit single-channel depth PNG and converts it to metres (CV_32FC1): value / scale,
// 0 and every value in `invalid_raw` (e.g. 65535 for 7-Scenes) become 0. Checks the size
// against `expected_width` x `expected_height` when they are > 0.
StatusOr<cv::Mat> LoadDepthMetres(const std::string& path, double scale, int expected_width,
                                  int expected_height, int invalid_raw = -1);
// Raw 16-bit depth to metres: value * float(1 / scale); 0 and `invalid_raw` become 0. The one
// conversion every reader uses, so a write/read round trip is bit-exact.
cv::Mat DepthRawToMetres(const cv::Mat& raw16, double scale, int invalid_raw = -1);
// The width x height a JPEG's frame header (SOFn) declares, read without decoding; nothing when
// the bytes hold no frame header before the scan. Lets a reader refuse an image of the wrong
// size before OpenCV allocates what the header asks for (up to 2^30 pixels).
std::optional<cv::Size> JpegDimensions(const unsigned char* data, std::size_t size);

// The width x height a PNG's IHDR declares, read without decoding; nothing when the bytes are
// not a PNG.
std::optional<cv::Size> PngDimensions(const unsigned char* data, std::size_t size);
// The largest image a reader decodes when it expects no particular size: 8192 on a side and 64 M
// pixels (four times a 4K sensor) — a 778 kB PNG may declare 20000 x 20000 16-bit pixels.
inline constexpr int kMaxImageSide = 8192;
inline constexpr std::int64_t kMaxImagePixels = std::int64_t{8192} * 8192;
// Checks an image file's declared size (PNG or JPEG header) before it is decoded: equal to
// expected_width x expected_height when they are > 0, else within the bounds above. Files of
// other formats pass (OpenCV's own limit applies to them).
Status CheckDeclaredImageSize(const std::string& path, int expected_width, int expected_height);

// `relative`, a path a dataset's list file names, joined to the dataset folder `dir`; refused
// when it is absolute or climbs out of `dir` ('..'), naming `where` (file:line). Symbolic links
// inside the folder are the dataset owner's and are followed.
StatusOr<std::string> PathInsideDataset(const std::string& dir, const std::string& relative,
                                        const std::string& where);

// Loads a colour image as CV_8UC3 in RGB order, checking its size when expected_* > 0.
StatusOr<cv::Mat> LoadColourRgb(const std::string& path, int expected_width, int expected_height);

// A timestamped camera-to-world pose from a TUM/freiburg line "t tx ty tz qx qy qz qw".
struct StampedPose {
  double t = 0.0;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
};
// Reads a TUM-format trajectory; '#' lines and blank lines are skipped. Errors name file:line.
StatusOr<std::vector<StampedPose>> LoadTumTrajectory(const std::string& path);
// The pose at time `t`: interpolated (lerp + slerp) between the bracketing samples when both
// lie within `max_gap_s`, else the nearest sample within `max_gap_s`, else nothing.
std::optional<Eigen::Isometry3d> PoseAt(const std::vector<StampedPose>& trajectory, double t,
                                        double max_gap_s);

// Reads a 4x4 row-major matrix (16 numbers, whitespace-separated) such as 7-Scenes'
// frame-XXXXXX.pose.txt. Non-finite entries (7-Scenes marks lost poses with inf) give
// std::nullopt; unparsable text is kMalformed naming file:line.
StatusOr<std::optional<Eigen::Isometry3d>> LoadPoseMatrix(const std::string& path);

// "timestamp path" lines (TUM rgb.txt / depth.txt). Errors name file:line.
struct StampedPath {
  double t = 0.0;
  std::string path;
};
StatusOr<std::vector<StampedPath>> LoadStampedPaths(const std::string& path);

// Reads an intrinsics file: 4 or 8 numbers (fx fy cx cy [k1 k2 p1 p2]) or a 3x3 K matrix.
StatusOr<CameraIntrinsics> LoadIntrinsicsFile(const std::string& path, int width, int height);
// Resolves SourceOptions::intrinsics: preset name, inline values, or a file path.
StatusOr<CameraIntrinsics> ResolveIntrinsicsOverride(const std::string& spec, int width,
                                                     int height);

bool FileExists(const std::string& path);

// Whole-file read; kNotFound / kIoError name the file.
StatusOr<std::string> ReadTextFile(const std::string& path);

}  // namespace fr::dataset_io
