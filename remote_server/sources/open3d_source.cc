#include "remote_server/sources/open3d_source.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <string_view>

#include <nlohmann/json.hpp>

#include "remote_server/sources/dataset_io.h"

namespace fr {
namespace fs = std::filesystem;
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Natural order: digit runs compare as numbers ("frame2" < "frame10"), the rest as text.
bool NaturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i]));
    const bool db = std::isdigit(static_cast<unsigned char>(b[j]));
    if (da && db) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      // Compare the runs without leading zeros: length first, then digit by digit.
      std::size_t is = i, js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      if (ie - is != je - js) return ie - is < je - js;
      const int c = a.compare(is, ie - is, b, js, je - js);
      if (c != 0) return c < 0;
      i = ie, j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i, ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

// The last run of digits in a file's stem, -1 when none (or too long for an int64).
std::int64_t NumberInName(const std::string& stem) {
  std::size_t end = stem.size();
  while (end > 0 && !std::isdigit(static_cast<unsigned char>(stem[end - 1]))) --end;
  std::size_t begin = end;
  while (begin > 0 && std::isdigit(static_cast<unsigned char>(stem[begin - 1]))) --begin;
  if (begin == end || end - begin > 15) return -1;
  return std::stoll(stem.substr(begin, end - begin));
}

StatusOr<std::vector<fs::path>> ListImages(const fs::path& dir,
                                           const std::vector<std::string>& extensions) {
  std::error_code ec;
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    const std::string ext = Lower(entry.path().extension().string());
    if (std::find(extensions.begin(), extensions.end(), ext) != extensions.end())
      files.push_back(entry.path());
  }
  if (ec) return IoError(dir.string() + ": " + ec.message());
  std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
    return NaturalLess(a.filename().string(), b.filename().string());
  });
  return files;
}

std::string FirstExisting(const fs::path& dir, std::initializer_list<const char*> names) {
  for (const char* n : names) {
    if (dataset_io::FileExists((dir / n).string())) return (dir / n).string();
  }
  return "";
}

// The folder's trajectory: trajectory.log or odometry.log (Open3D's names), else the one
// "<sequence>-traj.txt" (Augmented ICL-NUIM's ground truth, as Open3D's dataset module lays it
// out: livingroom1-traj.txt); "" when there is none, an error when several such files compete.
StatusOr<std::string> FindTrajectory(const fs::path& root) {
  const std::string named = FirstExisting(root, {"trajectory.log", "odometry.log"});
  if (!named.empty()) return named;
  std::error_code ec;
  std::vector<std::string> found;
  for (const auto& entry : fs::directory_iterator(root, ec)) {
    const std::string name = entry.path().filename().string();
    constexpr std::string_view kSuffix = "-traj.txt";
    if (name.size() > kSuffix.size() &&
        name.compare(name.size() - kSuffix.size(), kSuffix.size(), kSuffix) == 0 &&
        entry.is_regular_file(ec)) {
      found.push_back(entry.path().string());
    }
  }
  if (ec) return IoError(root.string() + ": " + ec.message());
  if (found.size() > 1) {
    std::sort(found.begin(), found.end());
    return InvalidArgumentError(root.string() + ": several trajectories (" + found[0] + ", " +
                                found[1] + (found.size() > 2 ? ", ..." : "") +
                                "); keep one, or name it trajectory.log");
  }
  return found.empty() ? std::string() : found.front();
}

}  // namespace

StatusOr<std::vector<Eigen::Isometry3d>> LoadRedwoodLog(const std::string& path) {
  FR_ASSIGN_OR_RETURN(const std::string text, dataset_io::ReadTextFile(path));
  std::istringstream in(text);
  std::vector<Eigen::Isometry3d> poses;
  std::string line;
  int line_no = 0;
  auto numbers = [](const std::string& l, std::vector<double>* v) {
    std::istringstream is(l);
    std::string token;
    v->clear();
    while (is >> token) {
      try {
        std::size_t used = 0;
        v->push_back(std::stod(token, &used));
        if (used != token.size()) return false;
      } catch (const std::exception&) {
        return false;
      }
    }
    return true;
  };
  std::vector<double> v;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (!numbers(line, &v) || v.size() != 3) {
      return MalformedError(path + ":" + std::to_string(line_no) +
                            ": expected a block's metadata line of three integers, got '" + line +
                            "'");
    }
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r) {
      if (!std::getline(in, line)) {
        return MalformedError(path + ":" + std::to_string(line_no) + ": the block ends after " +
                              std::to_string(r) + " of the matrix's 4 rows");
      }
      ++line_no;
      if (!numbers(line, &v) || v.size() != 4) {
        return MalformedError(path + ":" + std::to_string(line_no) +
                              ": expected a matrix row of 4 numbers, got '" + line + "'");
      }
      for (int c = 0; c < 4; ++c) m(r, c) = v[c];
    }
    if (!m.allFinite() ||
        (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-6) {
      return MalformedError(path + ":" + std::to_string(line_no) +
                            ": the matrix is not a finite rigid transform (last row 0 0 0 1)");
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.matrix() = m;
    const Eigen::Matrix3d R = T.linear();
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-3 || R.determinant() < 0) {
      return MalformedError(path + ":" + std::to_string(line_no) +
                            ": the matrix's rotation is not orthonormal");
    }
    poses.push_back(T);
  }
  return poses;
}

StatusOr<CameraIntrinsics> LoadOpen3dIntrinsicJson(const std::string& path) {
  FR_ASSIGN_OR_RETURN(const std::string text, dataset_io::ReadTextFile(path));
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return MalformedError(path + ": not a JSON object");
  auto integer = [&](const char* key) -> StatusOr<int> {
    if (!j.contains(key) || !j[key].is_number_integer())
      return MalformedError(path + ": '" + key + "' must be an integer");
    const auto v = j[key].get<std::int64_t>();
    if (v <= 0 || v > 8192) return MalformedError(path + ": '" + key + "' out of 1..8192");
    return static_cast<int>(v);
  };
  CameraIntrinsics k;
  FR_ASSIGN_OR_RETURN(k.width, integer("width"));
  FR_ASSIGN_OR_RETURN(k.height, integer("height"));
  const auto& m = j.contains("intrinsic_matrix") ? j["intrinsic_matrix"] : nlohmann::json();
  if (!m.is_array() || m.size() != 9) {
    return MalformedError(path + ": 'intrinsic_matrix' must be an array of 9 numbers");
  }
  double v[9];
  for (int i = 0; i < 9; ++i) {
    if (!m[i].is_number()) return MalformedError(path + ": 'intrinsic_matrix' must be numbers");
    v[i] = m[i].get<double>();
  }
  // Column-major 3x3 K: [fx 0 0, 0 fy 0, cx cy 1].
  k.fx = v[0], k.fy = v[4], k.cx = v[6], k.cy = v[7];
  Status s = k.Validate();
  if (!s.ok()) return s.WithContext(path);
  return k;
}

StatusOr<std::unique_ptr<Open3dSource>> Open3dSource::Open(const std::string& dir,
                                                           const SourceOptions& options,
                                                           const std::string& uri) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFoundError(dir + ": not a directory");
  const fs::path root(dir);
  fs::path colour_dir;
  for (const char* name : {"color", "colors", "image", "rgb"}) {
    if (fs::is_directory(root / name, ec)) {
      colour_dir = root / name;
      break;
    }
  }
  if (colour_dir.empty()) {
    return NotFoundError(dir + ": no color/ (or colors/, image/, rgb/) folder");
  }
  const std::string depth_name = options.depth_folder.empty() ? "depth" : options.depth_folder;
  const fs::path depth_dir = root / depth_name;
  if (!fs::is_directory(depth_dir, ec)) {
    return NotFoundError(dir + ": no " + depth_name + "/ folder");
  }
  FR_ASSIGN_OR_RETURN(const auto colours, ListImages(colour_dir, {".png", ".jpg", ".jpeg"}));
  FR_ASSIGN_OR_RETURN(const auto depths, ListImages(depth_dir, {".png"}));
  if (depths.empty()) return NotFoundError(depth_dir.string() + ": no PNG depth images");
  if (colours.size() != depths.size()) {
    return InvalidArgumentError(dir + ": " + std::to_string(colours.size()) + " colour images in " +
                                colour_dir.filename().string() + "/ but " +
                                std::to_string(depths.size()) + " depth images in " + depth_name +
                                "/ (they are paired by sorted name)");
  }
  auto src = std::unique_ptr<Open3dSource>(new Open3dSource());
  src->depth_scale_ = options.depth_scale > 0.0 ? options.depth_scale : 1000.0;
  for (std::size_t i = 0; i < depths.size(); ++i) {
    src->frames_.push_back(
        {colours[i].string(), depths[i].string(), NumberInName(depths[i].stem().string())});
  }
  int width = 640, height = 480;
  {
    auto d = dataset_io::LoadDepthMetres(src->frames_.front().depth, src->depth_scale_, 0, 0);
    if (!d.ok()) return d.status();
    width = d->cols, height = d->rows;
  }
  CameraIntrinsics k;
  const std::string json = FirstExisting(root, {"camera_intrinsic.json", "intrinsic.json"});
  if (!options.intrinsics.empty()) {
    FR_ASSIGN_OR_RETURN(k,
                        dataset_io::ResolveIntrinsicsOverride(options.intrinsics, width, height));
  } else if (!json.empty()) {
    FR_ASSIGN_OR_RETURN(k, LoadOpen3dIntrinsicJson(json));
    if (k.width != width || k.height != height) {
      return InvalidArgumentError(json + ": " + std::to_string(k.width) + "x" +
                                  std::to_string(k.height) + " but the depth images are " +
                                  std::to_string(width) + "x" + std::to_string(height));
    }
  } else {
    FR_ASSIGN_OR_RETURN(k, IntrinsicsPreset("primesense"));
    k.width = width, k.height = height;
  }
  FR_ASSIGN_OR_RETURN(const std::string log, FindTrajectory(root));
  if (!log.empty()) {
    FR_ASSIGN_OR_RETURN(src->poses_, LoadRedwoodLog(log));
    if (src->poses_.size() > src->frames_.size()) {
      return InvalidArgumentError(log + ": " + std::to_string(src->poses_.size()) + " poses for " +
                                  std::to_string(src->frames_.size()) + " frames");
    }
  }
  src->info_.uri = uri;
  src->info_.kind = "open3d";
  src->info_.intrinsics = k;
  src->info_.frame_count = static_cast<std::int64_t>(src->frames_.size());
  src->info_.has_ground_truth = !src->poses_.empty();
  src->info_.nominal_rate_hz = kRateHz;
  return src;
}

StatusOr<RgbdFrame> Open3dSource::ReadFrame(std::int64_t index) {
  if (index < 0 || index >= info_.frame_count) {
    return OutOfRangeError(info_.uri + ": frame " + std::to_string(index) + " is past the end (" +
                           std::to_string(info_.frame_count) + " frames)");
  }
  const Frame& frame = frames_[static_cast<std::size_t>(index)];
  const auto& k = info_.intrinsics;
  RgbdFrame f;
  f.index = index;
  f.source_id = frame.number;
  f.timestamp_us = std::llround(static_cast<double>(index) * 1e6 / kRateHz);
  f.intrinsics = k;
  FR_ASSIGN_OR_RETURN(f.depth_m,
                      dataset_io::LoadDepthMetres(frame.depth, depth_scale_, k.width, k.height));
  FR_ASSIGN_OR_RETURN(f.rgb, dataset_io::LoadColourRgb(frame.colour, k.width, k.height));
  if (static_cast<std::size_t>(index) < poses_.size()) f.T_world_camera = poses_[index];
  return f;
}

}  // namespace fr
