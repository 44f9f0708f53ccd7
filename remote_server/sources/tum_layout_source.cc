#include "remote_server/sources/tum_layout_source.h"

#include <cmath>
#include <filesystem>

namespace fr {
namespace fs = std::filesystem;

namespace {

// Associates each depth stamp with the nearest colour stamp within max_gap (one-to-one, greedy
// on increasing gap, like TUM's associate.py).
std::vector<std::pair<std::size_t, std::size_t>> AssociateNearest(
    const std::vector<dataset_io::StampedPath>& depth,
    const std::vector<dataset_io::StampedPath>& rgb, double max_gap) {
  struct Candidate {
    double gap;
    std::size_t d, r;
  };
  std::vector<Candidate> candidates;
  for (std::size_t d = 0; d < depth.size(); ++d) {
    auto it = std::lower_bound(rgb.begin(), rgb.end(), depth[d].t,
                               [](const dataset_io::StampedPath& p, double t) { return p.t < t; });
    for (auto c : {it, it == rgb.begin() ? rgb.end() : it - 1}) {
      if (c == rgb.end()) continue;
      const double gap = std::abs(c->t - depth[d].t);
      if (gap <= max_gap) candidates.push_back({gap, d, static_cast<std::size_t>(c - rgb.begin())});
    }
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.gap < b.gap; });
  std::vector<bool> d_used(depth.size()), r_used(rgb.size());
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (const auto& c : candidates) {
    if (d_used[c.d] || r_used[c.r]) continue;
    d_used[c.d] = r_used[c.r] = true;
    pairs.emplace_back(c.d, c.r);
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

bool LooksLikeDepthPath(const std::string& p) { return p.find("depth") != std::string::npos; }

}  // namespace

StatusOr<std::unique_ptr<TumLayoutSource>> TumLayoutSource::Open(const std::string& dir,
                                                                 Flavour flavour,
                                                                 const SourceOptions& options,
                                                                 const std::string& uri) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFoundError(dir + ": not a directory");
  auto src = std::unique_ptr<TumLayoutSource>(new TumLayoutSource());
  src->dir_ = dir;
  src->max_gap_s_ = options.max_gap_s;
  src->depth_scale_ = options.depth_scale > 0.0 ? options.depth_scale : 5000.0;
  const std::string assoc_path = (fs::path(dir) / "associations.txt").string();
  std::vector<double> stamps;
  if (dataset_io::FileExists(assoc_path)) {
    FR_ASSIGN_OR_RETURN(const std::string text, dataset_io::ReadTextFile(assoc_path));
    std::istringstream is(text);
    std::string line;
    for (int line_no = 1; std::getline(is, line); ++line_no) {
      if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
      std::istringstream ls(line);
      std::string ta, pa, tb, pb;
      if (!(ls >> ta >> pa >> tb >> pb)) {
        return MalformedError(assoc_path + ":" + std::to_string(line_no) +
                              ": expected 't path t path', got '" + line + "'");
      }
      char* end = nullptr;
      const double t_a = std::strtod(ta.c_str(), &end);
      const bool ta_ok = end != ta.c_str() && *end == '\0';
      const double t_b = std::strtod(tb.c_str(), &end);
      if (!ta_ok || end == tb.c_str() || *end != '\0') {
        return MalformedError(assoc_path + ":" + std::to_string(line_no) +
                              ": timestamps are not numbers in '" + line + "'");
      }
      const std::string where = assoc_path + ":" + std::to_string(line_no);
      FR_ASSIGN_OR_RETURN(const std::string full_a, dataset_io::PathInsideDataset(dir, pa, where));
      FR_ASSIGN_OR_RETURN(const std::string full_b, dataset_io::PathInsideDataset(dir, pb, where));
      Entry e;
      if (LooksLikeDepthPath(pa) && !LooksLikeDepthPath(pb)) {
        e = {t_a, full_a, full_b};
      } else {
        e = {t_b, full_b, full_a};
      }
      src->entries_.push_back(e);
      stamps.push_back(e.t_depth);
    }
  } else {
    const std::string rgb_list = (fs::path(dir) / "rgb.txt").string();
    const std::string depth_list = (fs::path(dir) / "depth.txt").string();
    if (!dataset_io::FileExists(rgb_list) || !dataset_io::FileExists(depth_list)) {
      return NotFoundError(dir + ": neither associations.txt nor rgb.txt + depth.txt found");
    }
    FR_ASSIGN_OR_RETURN(auto rgb, dataset_io::LoadStampedPaths(rgb_list));
    FR_ASSIGN_OR_RETURN(auto depth, dataset_io::LoadStampedPaths(depth_list));
    auto by_time = [](const dataset_io::StampedPath& a, const dataset_io::StampedPath& b) {
      return a.t < b.t;
    };
    std::sort(rgb.begin(), rgb.end(), by_time);
    std::sort(depth.begin(), depth.end(), by_time);
    for (const auto& [d, r] : AssociateNearest(depth, rgb, options.max_gap_s)) {
      FR_ASSIGN_OR_RETURN(const std::string depth_path,
                          dataset_io::PathInsideDataset(dir, depth[d].path, depth_list));
      FR_ASSIGN_OR_RETURN(const std::string rgb_path,
                          dataset_io::PathInsideDataset(dir, rgb[r].path, rgb_list));
      src->entries_.push_back({depth[d].t, depth_path, rgb_path});
      stamps.push_back(depth[d].t);
    }
  }
  if (src->entries_.empty()) return NotFoundError(dir + ": the frame list is empty");

  const bool integer_stamps =
      std::all_of(stamps.begin(), stamps.end(), [](double t) { return t == std::floor(t); });
  src->stamp_to_seconds_ = (flavour == Flavour::kIclNuim && integer_stamps) ? 1.0 / 30.0 : 1.0;

  // Ground truth.
  std::string gt_path = (fs::path(dir) / "groundtruth.txt").string();
  if (!dataset_io::FileExists(gt_path)) {
    gt_path.clear();
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      if (entry.path().string().size() > 13 &&
          entry.path().string().rfind(".gt.freiburg") == entry.path().string().size() - 12) {
        gt_path = entry.path().string();
        break;
      }
    }
  }
  if (!gt_path.empty()) {
    FR_ASSIGN_OR_RETURN(src->trajectory_, dataset_io::LoadTumTrajectory(gt_path));
  }

  // Image size from the first readable depth image.
  int width = 640, height = 480;
  {
    const std::string& first = src->entries_.front().depth_path;
    auto d = dataset_io::LoadDepthMetres(first, src->depth_scale_, 0, 0);
    if (d.ok()) width = d->cols, height = d->rows;
  }

  CameraIntrinsics k;
  const std::string calib = (fs::path(dir) / "calibration.txt").string();
  if (!options.intrinsics.empty()) {
    FR_ASSIGN_OR_RETURN(k,
                        dataset_io::ResolveIntrinsicsOverride(options.intrinsics, width, height));
  } else if (dataset_io::FileExists(calib)) {
    FR_ASSIGN_OR_RETURN(k, dataset_io::LoadIntrinsicsFile(calib, width, height));
  } else {
    FR_ASSIGN_OR_RETURN(k, IntrinsicsPreset(flavour == Flavour::kIclNuim ? "icl" : "tum"));
    k.width = width, k.height = height;
  }

  src->info_.uri = uri;
  src->info_.kind = flavour == Flavour::kIclNuim ? "icl" : "tum";
  src->info_.intrinsics = k;
  src->info_.frame_count = static_cast<std::int64_t>(src->entries_.size());
  src->info_.has_ground_truth = !src->trajectory_.empty();
  src->info_.nominal_rate_hz = 30.0;
  return src;
}

StatusOr<RgbdFrame> TumLayoutSource::ReadFrame(std::int64_t index) {
  if (index < 0 || index >= static_cast<std::int64_t>(entries_.size())) {
    return OutOfRangeError(dir_ + ": frame " + std::to_string(index) + " is past the end (" +
                           std::to_string(entries_.size()) + " frames)");
  }
  const Entry& e = entries_[index];
  const auto& k = info_.intrinsics;
  RgbdFrame f;
  f.index = index;
  f.timestamp_us = std::llround(e.t_depth * stamp_to_seconds_ * 1e6);
  f.intrinsics = k;
  FR_ASSIGN_OR_RETURN(f.depth_m,
                      dataset_io::LoadDepthMetres(e.depth_path, depth_scale_, k.width, k.height));
  FR_ASSIGN_OR_RETURN(f.rgb, dataset_io::LoadColourRgb(e.rgb_path, k.width, k.height));
  if (!trajectory_.empty()) {
    // Trajectory stamps are in the same unit as the frame list's.
    f.T_world_camera = dataset_io::PoseAt(trajectory_, e.t_depth, max_gap_s_ / stamp_to_seconds_);
  }
  return f;
}

}  // namespace fr
