#include "user_client/gaze_source.h"

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

namespace fr {
namespace {

constexpr float kDeg = static_cast<float>(M_PI / 180.0);

Eigen::Vector3f DirectionFromAngles(float yaw_deg, float pitch_deg) {
  // Yaw about the head's y (down) axis towards +x, pitch towards -y (up).
  const float yaw = yaw_deg * kDeg, pitch = pitch_deg * kDeg;
  return Eigen::Vector3f(std::sin(yaw) * std::cos(pitch), -std::sin(pitch),
                         std::cos(yaw) * std::cos(pitch))
      .normalized();
}

GazeSample FromHead(const Eigen::Isometry3f& head, const Eigen::Vector3f& dir_head) {
  GazeSample s;
  s.T_world_head = head;
  s.origin_m = head.translation();
  s.direction = (head.linear() * dir_head).normalized();
  return s;
}

// Spherical interpolation between unit vectors.
Eigen::Vector3f Slerp(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float t) {
  const float c = std::clamp(a.dot(b), -1.0f, 1.0f);
  const float angle = std::acos(c);
  if (angle < 1e-6f) return a;
  return ((std::sin((1 - t) * angle) * a + std::sin(t * angle) * b) / std::sin(angle)).normalized();
}

}  // namespace

FixedGazeSource::FixedGazeSource(const Eigen::Isometry3f& T_world_head, float yaw_deg,
                                 float pitch_deg)
    : head_(T_world_head), yaw_deg_(yaw_deg), pitch_deg_(pitch_deg) {}

GazeSample FixedGazeSource::Sample(double) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return FromHead(head_, DirectionFromAngles(yaw_deg_, pitch_deg_));
}

void FixedGazeSource::SetAngles(float yaw_deg, float pitch_deg) {
  std::lock_guard<std::mutex> lock(mutex_);
  yaw_deg_ = yaw_deg;
  pitch_deg_ = pitch_deg;
}

ScanpathGazeSource::ScanpathGazeSource(const Eigen::Isometry3f& T_world_head,
                                       const ScanpathOptions& o)
    : head_(T_world_head) {
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> fixation(o.fixation_min_s, o.fixation_max_s);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto target = [&] {
    // Uniform over the cone's solid angle.
    const double cos_max = std::cos(o.max_eccentricity_deg * M_PI / 180.0);
    const double z = cos_max + (1.0 - cos_max) * unit(rng);
    const double phi = 2 * M_PI * unit(rng);
    const double r = std::sqrt(1 - z * z);
    return Eigen::Vector3f(static_cast<float>(r * std::cos(phi)),
                           static_cast<float>(r * std::sin(phi)), static_cast<float>(z));
  };
  Eigen::Vector3f current = Eigen::Vector3f::UnitZ();
  double t = 0.0;
  while (t < o.duration_s) {
    const Eigen::Vector3f next = target();
    const double amplitude_deg =
        std::acos(std::clamp(current.dot(next), -1.0f, 1.0f)) * 180.0 / M_PI;
    // Main sequence: saccade duration ≈ 2.2 ms/deg + 21 ms (Carpenter 1988).
    const double saccade_s = (2.2 * amplitude_deg + 21.0) / 1000.0;
    segments_.push_back({t, t + saccade_s, t + saccade_s + fixation(rng), current, next});
    t = segments_.back().end_s;
    current = next;
  }
  period_s_ = t;
}

GazeSample ScanpathGazeSource::Sample(double t_s) const {
  const double t = std::fmod(std::max(0.0, t_s), period_s_);
  auto it = std::upper_bound(segments_.begin(), segments_.end(), t,
                             [](double v, const Segment& s) { return v < s.end_s; });
  if (it == segments_.end()) it = segments_.end() - 1;
  Eigen::Vector3f dir = it->to;
  if (t < it->saccade_end_s) {
    // Smooth (cosine) velocity profile through the saccade.
    const double u = (t - it->start_s) / (it->saccade_end_s - it->start_s);
    dir = Slerp(it->from, it->to,
                static_cast<float>(0.5 - 0.5 * std::cos(M_PI * std::clamp(u, 0.0, 1.0))));
  }
  return FromHead(head_, dir);
}

RecordedGazeSource::RecordedGazeSource(std::vector<Record> records, bool head_frame,
                                       const Eigen::Isometry3f& T_world_head)
    : records_(std::move(records)), head_frame_(head_frame), head_(T_world_head) {}

GazeSample RecordedGazeSource::Sample(double t_s) const {
  if (records_.empty()) return FromHead(head_, Eigen::Vector3f::UnitZ());
  const double t = records_.front().t_s + t_s;
  auto it = std::lower_bound(records_.begin(), records_.end(), t,
                             [](const Record& r, double v) { return r.t_s < v; });
  const Record* a = it == records_.begin() ? &*it : &*(it - 1);
  const Record* b = it == records_.end() ? a : &*it;
  const float u = b->t_s > a->t_s ? static_cast<float>((t - a->t_s) / (b->t_s - a->t_s)) : 0.0f;
  const Eigen::Vector3f dir = Slerp(a->direction, b->direction, std::clamp(u, 0.0f, 1.0f));
  if (head_frame_) return FromHead(head_, dir);
  GazeSample s;
  s.origin_m = a->origin + u * (b->origin - a->origin);
  s.direction = dir;
  s.T_world_head = a->has_head ? a->T_world_head : head_;
  if (!a->has_head) s.T_world_head.translation() = s.origin_m;
  return s;
}

StatusOr<std::vector<RecordedGazeSource::Record>> LoadGazeCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError(path + ": cannot open gaze CSV");
  std::vector<RecordedGazeSource::Record> out;
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#' ||
        std::isalpha(static_cast<unsigned char>(line[first]))) {
      continue;  // blank, comment or header row
    }
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ls(line);
    std::vector<double> v;
    std::string token;
    while (ls >> token) {
      char* end = nullptr;
      const double x = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0') {
        return MalformedError(path + ":" + std::to_string(line_no) + ": '" + token +
                              "' is not a number");
      }
      v.push_back(x);
    }
    if (v.size() != 7 && v.size() != 23) {
      return MalformedError(path + ":" + std::to_string(line_no) +
                            ": expected 7 values (t, origin, "
                            "direction) or 23 (+ 16 head pose values), got " +
                            std::to_string(v.size()));
    }
    RecordedGazeSource::Record r;
    r.t_s = v[0];
    r.origin = Eigen::Vector3f(v[1], v[2], v[3]).cast<float>();
    const Eigen::Vector3f d = Eigen::Vector3d(v[4], v[5], v[6]).cast<float>();
    if (!(d.norm() > 1e-6f)) {
      return MalformedError(path + ":" + std::to_string(line_no) + ": zero gaze direction");
    }
    r.direction = d.normalized();
    if (v.size() == 23) {
      Eigen::Matrix4f m;
      for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = static_cast<float>(v[7 + i]);
      r.has_head = true;
      r.T_world_head.matrix() = m;
    }
    if (!out.empty() && r.t_s < out.back().t_s) {
      return MalformedError(path + ":" + std::to_string(line_no) + ": time goes backwards");
    }
    out.push_back(r);
  }
  if (out.empty()) return MalformedError(path + ": no gaze samples");
  return out;
}

StatusOr<std::vector<RecordedGazeSource::Record>> LoadViveGaze(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError(path + ": cannot open Vive recording");
  std::string line;
  if (!std::getline(in, line)) return MalformedError(path + ": empty file");
  std::vector<std::string> header;
  {
    std::istringstream hs(line);
    std::string col;
    while (std::getline(hs, col, ';')) header.push_back(col);
  }
  auto column = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return static_cast<int>(i);
    }
    return -1;
  };
  const int t_col = column("time(100ns)"), vl = column("eye_valid_L"), vr = column("eye_valid_R");
  const int l[3] = {column("gaze_direct_L.x"), column("gaze_direct_L.y"),
                    column("gaze_direct_L.z")};
  const int r[3] = {column("gaze_direct_R.x"), column("gaze_direct_R.y"),
                    column("gaze_direct_R.z")};
  for (int c : {t_col, vl, vr, l[0], l[1], l[2], r[0], r[1], r[2]}) {
    if (c < 0)
      return MalformedError(path +
                            ": missing SRanipal column (time(100ns), eye_valid_*, gaze_direct_*)");
  }
  std::vector<RecordedGazeSource::Record> out;
  double t0 = -1;
  for (int line_no = 2; std::getline(in, line); ++line_no) {
    std::vector<std::string> cells;
    std::istringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ';')) cells.push_back(cell);
    if (cells.size() < header.size()) continue;  // truncated row
    const bool left = cells[vl] == "31", right = cells[vr] == "31";
    if (!left && !right) continue;
    Eigen::Vector3f d = Eigen::Vector3f::Zero();
    auto add = [&](const int* cols) {
      d += Eigen::Vector3f(std::strtof(cells[cols[0]].c_str(), nullptr),
                           std::strtof(cells[cols[1]].c_str(), nullptr),
                           std::strtof(cells[cols[2]].c_str(), nullptr));
    };
    if (left) add(l);
    if (right) add(r);
    if (!(d.norm() > 1e-6f)) continue;
    // SRanipal: x left, y up, z forward -> head frame: x right, y down, z forward.
    d = Eigen::Vector3f(-d.x(), -d.y(), d.z()).normalized();
    const double ticks = std::strtod(cells[t_col].c_str(), nullptr);
    if (t0 < 0) t0 = ticks;
    RecordedGazeSource::Record rec;
    rec.t_s = (ticks - t0) * 1e-7;
    rec.direction = d;
    rec.origin = Eigen::Vector3f::Zero();
    if (!out.empty() && rec.t_s <= out.back().t_s) continue;  // repeated samples
    out.push_back(rec);
  }
  if (out.empty()) return MalformedError(path + ": no valid gaze samples");
  return out;
}

MouseGazeSource::MouseGazeSource(const Eigen::Isometry3f& T_world_head, float vertical_fov_deg,
                                 float aspect)
    : head_(T_world_head), tan_half_v_(std::tan(vertical_fov_deg * kDeg / 2)), aspect_(aspect) {}

GazeSample MouseGazeSource::Sample(double) const {
  std::lock_guard<std::mutex> lock(mutex_);
  // Through the cursor: image x right, y down in the head's camera frame.
  const Eigen::Vector3f dir(ndc_x_ * tan_half_v_ * aspect_, -ndc_y_ * tan_half_v_, 1.0f);
  return FromHead(head_, dir.normalized());
}

void MouseGazeSource::SetCursor(float x, float y) {
  std::lock_guard<std::mutex> lock(mutex_);
  ndc_x_ = std::clamp(x, -1.0f, 1.0f);
  ndc_y_ = std::clamp(y, -1.0f, 1.0f);
}

void MouseGazeSource::SetHead(const Eigen::Isometry3f& T_world_head) {
  std::lock_guard<std::mutex> lock(mutex_);
  head_ = T_world_head;
}

Eigen::Isometry3f MouseGazeSource::head() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return head_;
}

StatusOr<std::unique_ptr<GazeSource>> MakeGazeSource(const std::string& spec,
                                                     const Eigen::Isometry3f& T_world_head) {
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string arg = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (kind == "fixed") {
    float yaw = 0, pitch = 0;
    if (!arg.empty() && std::sscanf(arg.c_str(), "%f,%f", &yaw, &pitch) != 2) {
      return InvalidArgumentError("gaze 'fixed:" + arg + "': expected fixed:<yaw_deg>,<pitch_deg>");
    }
    return std::unique_ptr<GazeSource>(std::make_unique<FixedGazeSource>(T_world_head, yaw, pitch));
  }
  if (kind == "scanpath") {
    ScanpathOptions o;
    if (!arg.empty()) o.seed = static_cast<std::uint32_t>(std::strtoul(arg.c_str(), nullptr, 10));
    return std::unique_ptr<GazeSource>(std::make_unique<ScanpathGazeSource>(T_world_head, o));
  }
  if (kind == "csv" || kind == "vive") {
    if (arg.empty())
      return InvalidArgumentError("gaze '" + kind + "' needs a file: " + kind + ":<path>");
    auto records = kind == "csv" ? LoadGazeCsv(arg) : LoadViveGaze(arg);
    if (!records.ok()) return records.status();
    return std::unique_ptr<GazeSource>(std::make_unique<RecordedGazeSource>(
        std::move(records).value(), kind == "vive", T_world_head));
  }
  return InvalidArgumentError(
      "unknown gaze source '" + spec +
      "' (fixed[:yaw,pitch], scanpath[:seed], csv:<file>, vive:<file>, mouse)");
}

}  // namespace fr
