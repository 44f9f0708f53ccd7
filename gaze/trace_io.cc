#include "gaze/trace_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>

#include "core/units.h"
#include "gaze/eye_pair.h"

namespace fr::gaze {
namespace {

std::string Where(const std::string& path, int line_no) {
  return path + ":" + std::to_string(line_no) + ": ";
}

// Parses a whole cell as a finite number.
bool ParseNumber(const std::string& cell, double* out) {
  const char* begin = cell.c_str();
  while (std::isspace(static_cast<unsigned char>(*begin))) ++begin;
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  if (end == begin) return false;
  while (std::isspace(static_cast<unsigned char>(*end))) ++end;
  if (*end != '\0' || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

}  // namespace

StatusOr<Trace> LoadGazeCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError(path + ": cannot open gaze CSV");
  Trace trace;
  trace.head_frame = false;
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
      double x = 0;
      if (!ParseNumber(token, &x))
        return MalformedError(Where(path, line_no) + "'" + token + "' is not a finite number");
      v.push_back(x);
    }
    if (v.size() != 7 && v.size() != 23) {
      return MalformedError(Where(path, line_no) +
                            "expected 7 values (t, origin, direction) or 23 (+ 16 head pose "
                            "values), got " +
                            std::to_string(v.size()));
    }
    TraceSample s;
    s.t_s = v[0];
    s.origin = Eigen::Vector3d(v[1], v[2], v[3]).cast<float>();
    const Eigen::Vector3f d = Eigen::Vector3d(v[4], v[5], v[6]).cast<float>();
    if (!(d.norm() > 1e-6f)) return MalformedError(Where(path, line_no) + "zero gaze direction");
    s.direction = d.normalized();
    if (v.size() == 23) {
      Eigen::Matrix4f m;
      for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = static_cast<float>(v[7 + i]);
      s.has_head = true;
      s.T_world_head.matrix() = m;
    }
    if (!trace.samples.empty() && !(s.t_s > trace.samples.back().t_s)) {
      return MalformedError(Where(path, line_no) + "time does not increase (" +
                            std::to_string(s.t_s) + " after " +
                            std::to_string(trace.samples.back().t_s) + ")");
    }
    trace.samples.push_back(s);
  }
  if (trace.samples.empty()) return MalformedError(path + ": no gaze samples");
  const double t0 = trace.samples.front().t_s;
  for (auto& s : trace.samples) s.t_s -= t0;
  return trace;
}

StatusOr<Trace> LoadViveGaze(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError(path + ": cannot open Vive recording");
  std::string line;
  if (!std::getline(in, line)) return MalformedError(path + ": empty file");
  if (!line.empty() && line.back() == '\r') line.pop_back();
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
  const int t_col = column("time(100ns)");
  const int valid_col[2] = {column("eye_valid_L"), column("eye_valid_R")};
  const char* axes[3] = {"x", "y", "z"};
  int dir_col[2][3], origin_col[2][3];
  for (int e = 0; e < 2; ++e) {
    for (int a = 0; a < 3; ++a) {
      dir_col[e][a] = column(std::string("gaze_direct_") + (e == 0 ? "L." : "R.") + axes[a]);
      origin_col[e][a] =
          column(std::string("gaze_origin_") + (e == 0 ? "L." : "R.") + axes[a] + "(mm)");
    }
  }
  const bool has_origin =
      std::all_of(&origin_col[0][0], &origin_col[0][0] + 6, [](int c) { return c >= 0; });
  for (int c : {t_col, valid_col[0], valid_col[1], dir_col[0][0], dir_col[0][1], dir_col[0][2],
                dir_col[1][0], dir_col[1][1], dir_col[1][2]}) {
    if (c < 0) {
      return MalformedError(path +
                            ": missing SRanipal column (time(100ns), eye_valid_L/R, "
                            "gaze_direct_L/R.x/y/z) in the header row");
    }
  }
  // The headset's pose, when logged: Unity's left-handed world (x right, y up, z forward),
  // Euler angles in degrees applied Z, then X, then Y.
  const int rot_col[3] = {column("helmet_rot_x"), column("helmet_rot_y"), column("helmet_rot_z")};
  const int pos_col[3] = {column("helmet_pos_x"), column("helmet_pos_y"), column("helmet_pos_z")};
  const bool has_head = rot_col[0] >= 0 && rot_col[1] >= 0 && rot_col[2] >= 0;
  const bool has_position = pos_col[0] >= 0 && pos_col[1] >= 0 && pos_col[2] >= 0;
  Trace trace;
  trace.head_frame = true;
  trace.eyes = EyeCounts{};
  CyclopeanGaze cyclopean;
  double t0 = -1.0;
  Eigen::Vector3f last_direction = Eigen::Vector3f::Zero();
  std::string pending_error;  // a truncated row is an error unless it is the last one
  for (int line_no = 2; std::getline(in, line); ++line_no) {
    if (!pending_error.empty()) return MalformedError(pending_error);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::istringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ';')) cells.push_back(cell);
    if (cells.size() < header.size()) {
      pending_error = Where(path, line_no) + "row has " + std::to_string(cells.size()) +
                      " of the header's " + std::to_string(header.size()) + " columns";
      continue;
    }
    auto number = [&](int col, double* out) -> Status {
      if (!ParseNumber(cells[col], out)) {
        return MalformedError(Where(path, line_no) + "column '" + header[col] + "': '" +
                              cells[col] + "' is not a finite number");
      }
      return Status::Ok();
    };
    double ticks = 0;
    FR_RETURN_IF_ERROR(number(t_col, &ticks));
    if (t0 < 0) t0 = ticks;
    TraceSample s;
    s.t_s = (ticks - t0) * 1e-7;
    // Each eye's direction (and origin) when SRanipal marks it valid. One eye alone stands for
    // the pair (CyclopeanGaze): a recording may lose an eye for a stretch or throughout.
    std::optional<Eigen::Vector3f> eye_direction[2], eye_origin[2];
    for (int e = 0; e < 2; ++e) {
      double valid = 0;
      FR_RETURN_IF_ERROR(number(valid_col[e], &valid));
      if (static_cast<int>(valid) != 31) continue;  // SRanipal: 31 = every field valid
      Eigen::Vector3d v;
      for (int a = 0; a < 3; ++a) FR_RETURN_IF_ERROR(number(dir_col[e][a], &v[a]));
      if (!(v.norm() > 1e-6)) continue;
      // SRanipal: x left, y up, z forward -> head frame: x right, y down, z forward.
      eye_direction[e] = Eigen::Vector3f(-v.x(), -v.y(), v.z()).normalized();
      if (has_origin) {
        Eigen::Vector3d o;
        for (int a = 0; a < 3; ++a) FR_RETURN_IF_ERROR(number(origin_col[e][a], &o[a]));
        eye_origin[e] = Eigen::Vector3f(-o.x(), -o.y(), o.z()) * 1e-3f;
      }
    }
    const std::optional<EyePairSample> pair =
        cyclopean.Combine(eye_direction[0], eye_direction[1], eye_origin[0], eye_origin[1]);
    EyeCounts& counts = *trace.eyes;
    ++(eye_direction[0] && eye_direction[1] ? counts.binocular
       : eye_direction[0]                   ? counts.left_only
       : eye_direction[1]                   ? counts.right_only
                                            : counts.lost);
    if (has_head) {
      double r[3];
      for (int a = 0; a < 3; ++a) FR_RETURN_IF_ERROR(number(rot_col[a], &r[a]));
      const double k = DegToRad(1.0);
      const Eigen::Matrix3d unity = (Eigen::AngleAxisd(r[1] * k, Eigen::Vector3d::UnitY()) *
                                     Eigen::AngleAxisd(r[0] * k, Eigen::Vector3d::UnitX()) *
                                     Eigen::AngleAxisd(r[2] * k, Eigen::Vector3d::UnitZ()))
                                        .toRotationMatrix();
      // Into x right, y down, z forward: conjugate by the y flip (which also makes the
      // left-handed Unity frame right-handed).
      const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, 1).asDiagonal();
      s.has_head = true;
      s.T_world_head.linear() = (flip * unity * flip).cast<float>();
      if (has_position) {
        double p[3];
        for (int a = 0; a < 3; ++a) FR_RETURN_IF_ERROR(number(pos_col[a], &p[a]));
        s.T_world_head.translation() = Eigen::Vector3d(p[0], -p[1], p[2]).cast<float>();
      }
    }
    s.valid = pair.has_value();
    if (s.valid) {
      s.direction = pair->direction;
      s.origin = pair->origin;
      if (s.direction == last_direction) continue;  // stale: the tracker repeated its sample
      last_direction = s.direction;
    }
    if (!trace.samples.empty()) {
      if (s.t_s == trace.samples.back().t_s) continue;  // duplicated row
      if (s.t_s < trace.samples.back().t_s)
        return MalformedError(Where(path, line_no) + "time(100ns) goes backwards");
    }
    trace.samples.push_back(s);
  }
  const bool any_valid = std::any_of(trace.samples.begin(), trace.samples.end(),
                                     [](const TraceSample& s) { return s.valid; });
  if (!any_valid) return MalformedError(path + ": no valid gaze samples");
  return trace;
}

}  // namespace fr::gaze
