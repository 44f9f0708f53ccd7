#include "remote_server/sources/dataset_io.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace fr::dataset_io {
namespace {

std::string SizeString(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// Parses every whitespace-separated token of `line` as a double; false on any bad token.
bool ParseNumbers(const std::string& line, std::vector<double>* out, std::string* bad_token) {
  std::istringstream is(line);
  std::string token;
  out->clear();
  while (is >> token) {
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0') {
      *bad_token = token;
      return false;
    }
    out->push_back(v);
  }
  return true;
}

bool IsCommentOrBlank(const std::string& line) {
  const auto first = line.find_first_not_of(" \t\r");
  return first == std::string::npos || line[first] == '#';
}

}  // namespace

bool FileExists(const std::string& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec);
}

StatusOr<std::string> ReadTextFile(const std::string& path) {
  if (!FileExists(path)) return NotFoundError(path + ": no such file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError(path + ": cannot open for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::optional<cv::Size> PngDimensions(const unsigned char* data, std::size_t size) {
  static constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (size < 24 || std::memcmp(data, kSignature, 8) != 0 || std::memcmp(data + 12, "IHDR", 4) != 0)
    return std::nullopt;
  auto be32 = [](const unsigned char* b) {
    return (std::uint32_t{b[0]} << 24) | (std::uint32_t{b[1]} << 16) | (std::uint32_t{b[2]} << 8) |
           std::uint32_t{b[3]};
  };
  const std::uint32_t width = be32(data + 16), height = be32(data + 20);
  if (width > 0x7FFFFFFFu || height > 0x7FFFFFFFu) return cv::Size(-1, -1);
  return cv::Size(static_cast<int>(width), static_cast<int>(height));
}

Status CheckDeclaredImageSize(const std::string& path, int expected_width, int expected_height) {
  // A JPEG's frame header follows its APPn segments (EXIF thumbnails may be tens of kB).
  constexpr std::size_t kHeadBytes = 256 * 1024;
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError(path + ": cannot open for reading");
  std::vector<unsigned char> head(kHeadBytes);
  in.read(reinterpret_cast<char*>(head.data()), static_cast<std::streamsize>(head.size()));
  const std::size_t n = static_cast<std::size_t>(in.gcount());
  std::optional<cv::Size> declared = PngDimensions(head.data(), n);
  if (!declared) declared = JpegDimensions(head.data(), n);
  if (!declared) return Status::Ok();
  const cv::Size d = *declared;
  if (expected_width > 0 && expected_height > 0) {
    if (d.width != expected_width || d.height != expected_height) {
      return MalformedError(path + ": image header declares " + SizeString(d.width, d.height) +
                            ", expected " + SizeString(expected_width, expected_height));
    }
    return Status::Ok();
  }
  if (d.width <= 0 || d.height <= 0 || d.width > kMaxImageSide || d.height > kMaxImageSide ||
      std::int64_t{d.width} * d.height > kMaxImagePixels) {
    return MalformedError(path + ": image header declares " + SizeString(d.width, d.height) +
                          ", beyond the " + std::to_string(kMaxImageSide) +
                          "-pixel side this reader decodes");
  }
  return Status::Ok();
}

StatusOr<std::string> PathInsideDataset(const std::string& dir, const std::string& relative,
                                        const std::string& where) {
  const std::filesystem::path p(relative);
  if (relative.empty() || p.is_absolute()) {
    return MalformedError(where + ": '" + relative +
                          "' is not a path relative to the dataset folder");
  }
  const std::filesystem::path normal = p.lexically_normal();
  if (!normal.empty() && *normal.begin() == "..") {
    return MalformedError(where + ": '" + relative + "' leads out of the dataset folder " + dir);
  }
  return (std::filesystem::path(dir) / normal).string();
}

StatusOr<cv::Mat> LoadDepthMetres(const std::string& path, double scale, int expected_width,
                                  int expected_height, int invalid_raw) {
  if (!FileExists(path)) return NotFoundError(path + ": depth image missing");
  FR_RETURN_IF_ERROR(CheckDeclaredImageSize(path, expected_width, expected_height));
  const cv::Mat raw = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  if (raw.empty()) return MalformedError(path + ": depth image cannot be decoded (corrupt?)");
  if (raw.type() != CV_16UC1) {
    return MalformedError(path + ": depth image must be 16-bit single-channel, got " +
                          std::to_string(raw.channels()) + " channel(s) of " +
                          (raw.depth() == CV_8U ? "8-bit" : "non-16-bit") + " data");
  }
  if (expected_width > 0 && (raw.cols != expected_width || raw.rows != expected_height)) {
    return MalformedError(path + ": depth image is " + SizeString(raw.cols, raw.rows) +
                          ", expected " + SizeString(expected_width, expected_height));
  }
  return DepthRawToMetres(raw, scale, invalid_raw);
}

cv::Mat DepthRawToMetres(const cv::Mat& raw, double scale, int invalid_raw) {
  cv::Mat depth(raw.rows, raw.cols, CV_32FC1);
  const float inv_scale = static_cast<float>(1.0 / scale);
  for (int v = 0; v < raw.rows; ++v) {
    const auto* src = raw.ptr<std::uint16_t>(v);
    auto* dst = depth.ptr<float>(v);
    for (int u = 0; u < raw.cols; ++u) {
      const int d = src[u];
      dst[u] = (d == 0 || d == invalid_raw) ? 0.0f : static_cast<float>(d) * inv_scale;
    }
  }
  return depth;
}

StatusOr<cv::Mat> LoadColourRgb(const std::string& path, int expected_width, int expected_height) {
  if (!FileExists(path)) return NotFoundError(path + ": colour image missing");
  FR_RETURN_IF_ERROR(CheckDeclaredImageSize(path, expected_width, expected_height));
  const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  if (bgr.empty()) return MalformedError(path + ": colour image cannot be decoded (corrupt?)");
  if (expected_width > 0 && (bgr.cols != expected_width || bgr.rows != expected_height)) {
    return MalformedError(path + ": colour image is " + SizeString(bgr.cols, bgr.rows) +
                          ", expected " + SizeString(expected_width, expected_height));
  }
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

StatusOr<std::vector<StampedPose>> LoadTumTrajectory(const std::string& path) {
  FR_ASSIGN_OR_RETURN(const std::string text, ReadTextFile(path));
  std::istringstream is(text);
  std::string line;
  std::vector<StampedPose> out;
  std::vector<double> v;
  std::string bad;
  for (int line_no = 1; std::getline(is, line); ++line_no) {
    if (IsCommentOrBlank(line)) continue;
    const std::string where = path + ":" + std::to_string(line_no);
    if (!ParseNumbers(line, &v, &bad)) {
      return MalformedError(where + ": pose line has a non-numeric token '" + bad + "'");
    }
    if (v.size() != 8) {
      return MalformedError(where + ": pose line needs 8 values (t tx ty tz qx qy qz qw), got " +
                            std::to_string(v.size()));
    }
    for (std::size_t i = 0; i < 4; ++i) {
      if (!std::isfinite(v[i])) {
        static const char* const kField[] = {"timestamp", "tx", "ty", "tz"};
        return MalformedError(where + ": pose line's " + kField[i] + " is not finite");
      }
    }
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    const double norm = q.norm();
    if (!std::isfinite(norm) || std::abs(norm - 1.0) > 1e-2) {
      return MalformedError(where + ": quaternion is not unit length (norm " +
                            std::to_string(norm) + ")");
    }
    q.normalize();
    StampedPose p;
    p.t = v[0];
    p.T_world_camera = Eigen::Isometry3d::Identity();
    p.T_world_camera.linear() = q.toRotationMatrix();
    p.T_world_camera.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    out.push_back(p);
  }
  for (std::size_t i = 1; i < out.size(); ++i) {
    if (out[i].t < out[i - 1].t) {
      return MalformedError(
          path + ": timestamps are not sorted (line with t=" + std::to_string(out[i].t) + ")");
    }
  }
  return out;
}

std::optional<Eigen::Isometry3d> PoseAt(const std::vector<StampedPose>& trajectory, double t,
                                        double max_gap_s) {
  if (trajectory.empty()) return std::nullopt;
  auto it = std::lower_bound(trajectory.begin(), trajectory.end(), t,
                             [](const StampedPose& p, double time) { return p.t < time; });
  if (it != trajectory.end() && it->t == t) return it->T_world_camera;
  if (it != trajectory.begin() && it != trajectory.end()) {
    const StampedPose& a = *(it - 1);
    const StampedPose& b = *it;
    if (t - a.t <= max_gap_s && b.t - t <= max_gap_s) {
      const double s = (t - a.t) / (b.t - a.t);
      const Eigen::Quaterniond qa(a.T_world_camera.linear());
      const Eigen::Quaterniond qb(b.T_world_camera.linear());
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = qa.slerp(s, qb).toRotationMatrix();
      T.translation() =
          (1.0 - s) * a.T_world_camera.translation() + s * b.T_world_camera.translation();
      return T;
    }
  }
  const StampedPose* best = nullptr;
  if (it != trajectory.end()) best = &*it;
  if (it != trajectory.begin()) {
    const StampedPose* prev = &*(it - 1);
    if (best == nullptr || t - prev->t < best->t - t) best = prev;
  }
  if (best != nullptr && std::abs(best->t - t) <= max_gap_s) return best->T_world_camera;
  return std::nullopt;
}

StatusOr<std::optional<Eigen::Isometry3d>> LoadPoseMatrix(const std::string& path) {
  FR_ASSIGN_OR_RETURN(const std::string text, ReadTextFile(path));
  std::istringstream is(text);
  std::string line;
  std::vector<double> all, v;
  std::string bad;
  for (int line_no = 1; std::getline(is, line); ++line_no) {
    if (IsCommentOrBlank(line)) continue;
    if (!ParseNumbers(line, &v, &bad)) {
      return MalformedError(path + ":" + std::to_string(line_no) +
                            ": pose matrix has a non-numeric token '" + bad + "'");
    }
    all.insert(all.end(), v.begin(), v.end());
  }
  if (all.size() != 16) {
    return MalformedError(path + ": pose matrix needs 16 numbers (4x4 row-major), got " +
                          std::to_string(all.size()));
  }
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = all[r * 4 + c];
  }
  if (!m.allFinite()) return std::optional<Eigen::Isometry3d>();
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  const double ortho_err = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
  if (ortho_err > 1e-2 || std::abs(R.determinant() - 1.0) > 1e-2 ||
      (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-6) {
    return MalformedError(path + ": pose matrix is not a rigid transform (|R^T R - I| = " +
                          std::to_string(ortho_err) + ")");
  }
  // Re-orthonormalise so that downstream code can rely on an exact rotation.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.translation() = m.topRightCorner<3, 1>();
  return std::optional<Eigen::Isometry3d>(T);
}

StatusOr<std::vector<StampedPath>> LoadStampedPaths(const std::string& path) {
  FR_ASSIGN_OR_RETURN(const std::string text, ReadTextFile(path));
  std::istringstream is(text);
  std::string line;
  std::vector<StampedPath> out;
  for (int line_no = 1; std::getline(is, line); ++line_no) {
    if (IsCommentOrBlank(line)) continue;
    std::istringstream ls(line);
    std::string t_text, file;
    ls >> t_text >> file;
    char* end = nullptr;
    const double t = std::strtod(t_text.c_str(), &end);
    if (end == t_text.c_str() || *end != '\0' || file.empty()) {
      return MalformedError(path + ":" + std::to_string(line_no) +
                            ": expected 'timestamp path', got '" + line + "'");
    }
    out.push_back({t, file});
  }
  return out;
}

std::optional<cv::Size> JpegDimensions(const unsigned char* data, std::size_t size) {
  if (size < 4 || data[0] != 0xFF || data[1] != 0xD8) return std::nullopt;
  std::size_t p = 2;
  while (p + 1 < size) {
    if (data[p] != 0xFF) return std::nullopt;
    while (p < size && data[p] == 0xFF) ++p;  // fill bytes
    if (p >= size) return std::nullopt;
    const unsigned char marker = data[p++];
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD8)) continue;  // no length
    if (marker == 0xD9 || marker == 0xDA) return std::nullopt;  // end, or the scan: no header
    if (p + 2 > size) return std::nullopt;
    const std::size_t length = (static_cast<std::size_t>(data[p]) << 8) | data[p + 1];
    if (length < 2 || p + length > size) return std::nullopt;
    const bool frame_header =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (frame_header) {
      if (length < 7) return std::nullopt;
      const int height = (data[p + 3] << 8) | data[p + 4];
      const int width = (data[p + 5] << 8) | data[p + 6];
      return cv::Size(width, height);
    }
    p += length;
  }
  return std::nullopt;
}

StatusOr<CameraIntrinsics> LoadIntrinsicsFile(const std::string& path, int width, int height) {
  FR_ASSIGN_OR_RETURN(const std::string text, ReadTextFile(path));
  std::vector<double> v;
  std::string bad;
  std::string flat = text;
  for (char& c : flat) {
    if (c == '\n' || c == '\r' || c == ',') c = ' ';
  }
  if (!ParseNumbers(flat, &v, &bad)) {
    return MalformedError(path + ": intrinsics file has a non-numeric token '" + bad + "'");
  }
  CameraIntrinsics k;
  k.width = width;
  k.height = height;
  if (v.size() == 9) {  // 3x3 K, row-major
    k.fx = v[0], k.fy = v[4], k.cx = v[2], k.cy = v[5];
  } else if (v.size() == 4 || v.size() == 8) {
    k.fx = v[0], k.fy = v[1], k.cx = v[2], k.cy = v[3];
    if (v.size() == 8) k.k1 = v[4], k.k2 = v[5], k.p1 = v[6], k.p2 = v[7];
  } else {
    return MalformedError(path + ": intrinsics file needs 4 or 8 values or a 3x3 matrix, got " +
                          std::to_string(v.size()) + " numbers");
  }
  Status s = k.Validate();
  if (!s.ok()) return s.WithContext(path);
  return k;
}

StatusOr<CameraIntrinsics> ResolveIntrinsicsOverride(const std::string& spec, int width,
                                                     int height) {
  if (FileExists(spec)) return LoadIntrinsicsFile(spec, width, height);
  if (!spec.empty() && (std::isdigit(static_cast<unsigned char>(spec[0])) || spec[0] == '.')) {
    return ParseIntrinsicsValues(spec, width, height);
  }
  auto preset = IntrinsicsPreset(spec);
  if (!preset.ok()) return preset.status();
  preset->width = width;
  preset->height = height;
  return preset;
}

}  // namespace fr::dataset_io
