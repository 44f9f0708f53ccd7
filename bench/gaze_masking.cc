#include "bench/gaze_masking.h"

#include <cmath>
#include <cstdlib>
#include <random>
#include <sstream>
#include <tuple>
#include <vector>

namespace fr::bench {
namespace {

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> cells;
  std::istringstream in(line);
  for (std::string c; std::getline(in, c, ';');) cells.push_back(c);
  return cells;
}

}  // namespace

StatusOr<MaskedLog> MaskViveLog(const std::string& log, const EyeMaskOptions& o,
                                const std::string& name) {
  std::istringstream in(log);
  std::string header_line;
  if (!std::getline(in, header_line)) return MalformedError(name + ": empty");
  if (!header_line.empty() && header_line.back() == '\r') header_line.pop_back();
  const std::vector<std::string> header = Split(header_line);
  auto column = [&](const std::string& c) -> int {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == c) return static_cast<int>(i);
    return -1;
  };
  int valid[2], dir[2][3];
  const int t_col = column("time(100ns)");
  for (int e = 0; e < 2; ++e) {
    const std::string side = e == 0 ? "L" : "R";
    valid[e] = column("eye_valid_" + side);
    for (int a = 0; a < 3; ++a) dir[e][a] = column("gaze_direct_" + side + "." + "xyz"[a]);
  }
  for (int c : {t_col, valid[0], valid[1], dir[0][0], dir[0][1], dir[0][2], dir[1][0], dir[1][1],
                dir[1][2]}) {
    if (c < 0) return MalformedError(name + ": not an SRanipal log (a column is missing)");
  }
  std::vector<std::vector<std::string>> rows;
  std::vector<double> t;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    rows.push_back(Split(line));
    if (rows.back().size() < header.size())
      return MalformedError(name + ": row " + std::to_string(rows.size() + 1) + " is short");
    const std::string& cell = rows.back()[t_col];
    char* end = nullptr;
    const double ticks = std::strtod(cell.c_str(), &end);
    if (end == cell.c_str() || *end != '\0' || !std::isfinite(ticks))
      return MalformedError(name + ": row " + std::to_string(rows.size() + 1) + ": time(100ns) '" +
                            cell + "' is not a number");
    t.push_back(ticks * 1e-7);
  }
  if (rows.empty()) return MalformedError(name + ": no rows");
  const int other = o.lost_throughout == EyeMaskOptions::Eye::kLeft ? 1 : 0;
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // The other eye's lost stretches: Poisson arrivals of blinks and dropouts, then flickers.
  std::vector<bool> lost(rows.size(), false);
  const double duration = t.back() - t.front();
  auto lose = [&](double start, double length) {
    for (std::size_t i = 0; i < rows.size(); ++i)
      if (t[i] - t.front() >= start && t[i] - t.front() < start + length) lost[i] = true;
  };
  for (const auto& [rate, shortest, longest] :
       {std::tuple{o.blinks_per_s, 0.1, 0.3}, std::tuple{o.dropouts_per_s, 0.1, 0.8}}) {
    if (!(rate > 0)) continue;
    std::exponential_distribution<double> gap(rate);
    for (double at = gap(rng); at < duration; at += gap(rng))
      lose(at, shortest + (longest - shortest) * u(rng));
  }
  for (std::size_t i = 0; i < rows.size(); ++i)
    if (u(rng) < o.flicker_probability) lost[i] = true;
  MaskedLog out;
  std::size_t lost_rows = 0;
  auto lose_eye = [&](std::vector<std::string>& row, int e, const std::vector<std::string>* prev) {
    row[valid[e]] = u(rng) < 0.5 ? "8" : "25";
    for (int a = 0; a < 3; ++a)
      row[dir[e][a]] = u(rng) < 0.5 || prev == nullptr ? "0" : (*prev)[dir[e][a]];
  };
  std::vector<std::string> previous;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::vector<std::string> original = rows[i];
    if (o.lost_throughout != EyeMaskOptions::Eye::kNone) lose_eye(rows[i], 1 - other, nullptr);
    if (lost[i]) {
      lose_eye(rows[i], other, previous.empty() ? nullptr : &previous);
      ++lost_rows;
    }
    previous = original;
  }
  out.lost_fraction = static_cast<double>(lost_rows) / rows.size();
  std::ostringstream text;
  text << header_line << "\n";
  for (const auto& row : rows) {
    for (std::size_t c = 0; c < row.size(); ++c) text << (c ? ";" : "") << row[c];
    text << "\n";
  }
  out.text = text.str();
  return out;
}

}  // namespace fr::bench
