#include "remote_server/sources/source_uri.h"

#include <array>
#include <cmath>

namespace fr {
namespace {

constexpr std::array<const char*, 7> kSchemes = {"icl", "tum",     "7scenes",  "open3d",
                                                 "klg", "openni2", "synthetic"};

StatusOr<double> ParseDouble(const std::string& key, const std::string& value) {
  try {
    std::size_t used = 0;
    double v = std::stod(value, &used);
    if (used == value.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  return InvalidArgumentError("source URI: query key '" + key + "': '" + value +
                              "' is not a number");
}

// An integral query value within [lo, hi] (a cast of anything else to an integer is undefined).
StatusOr<std::int64_t> ParseInteger(const std::string& key, const std::string& value, double lo,
                                    double hi) {
  FR_ASSIGN_OR_RETURN(const double v, ParseDouble(key, value));
  if (v != std::floor(v) || v < lo || v > hi) {
    return InvalidArgumentError("source URI: query key '" + key + "': '" + value +
                                "' is not an integer in [" + std::to_string(std::int64_t(lo)) +
                                ", " + std::to_string(std::int64_t(hi)) + "]");
  }
  return static_cast<std::int64_t>(v);
}

}  // namespace

Status SourceOptions::Validate() const {
  if (!(depth_scale >= 0.0) || !std::isfinite(depth_scale)) {
    return InvalidArgumentError("depth_scale must be >= 0 (0 = format default), got " +
                                std::to_string(depth_scale));
  }
  if (!(max_gap_s > 0.0)) {
    return InvalidArgumentError("max_gap_s must be > 0, got " + std::to_string(max_gap_s));
  }
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192) {
    return InvalidArgumentError("width/height must be in 1..8192, got " + std::to_string(width) +
                                "x" + std::to_string(height));
  }
  if (depth_noise != "none" && depth_noise != "kinect") {
    return InvalidArgumentError("noise must be none or kinect, got '" + depth_noise + "'");
  }
  if (!colour_camera.empty() && colour_camera != "registered" && colour_camera != "kinect1") {
    return InvalidArgumentError("colour must be registered or kinect1, got '" + colour_camera +
                                "'");
  }
  if (!depth_folder.empty() && (depth_folder.find('/') != std::string::npos ||
                                depth_folder == "." || depth_folder == "..")) {
    return InvalidArgumentError("depth must name a folder inside the source's folder, got '" +
                                depth_folder + "'");
  }
  if (!(synthetic_speed > 0.0 && synthetic_speed <= 10.0)) {
    return InvalidArgumentError("synthetic speed must be in (0, 10], got " +
                                std::to_string(synthetic_speed));
  }
  if (!(synthetic_hfov_deg == 0.0 || (synthetic_hfov_deg >= 20.0 && synthetic_hfov_deg <= 120.0))) {
    return InvalidArgumentError(
        "synthetic hfov must be 0 (the default) or in [20, 120] degrees, got " +
        std::to_string(synthetic_hfov_deg));
  }
  if (synthetic_frames <= 0) {
    return InvalidArgumentError("synthetic frames must be > 0, got " +
                                std::to_string(synthetic_frames));
  }
  return Status::Ok();
}

StatusOr<SourceUri> SourceUri::Parse(const std::string& text) {
  SourceUri uri;
  std::string rest = text;
  const auto q = rest.find('?');
  std::string query;
  if (q != std::string::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  const auto colon = rest.find(':');
  uri.scheme = rest.substr(0, colon);
  if (colon != std::string::npos) uri.path = rest.substr(colon + 1);
  bool known = false;
  std::string known_list;
  for (const char* s : kSchemes) {
    known = known || uri.scheme == s;
    known_list += known_list.empty() ? s : std::string(", ") + s;
  }
  if (!known) {
    return InvalidArgumentError("source URI '" + text + "': unknown scheme '" + uri.scheme +
                                "' (known: " + known_list + ")");
  }
  std::size_t start = 0;
  while (start < query.size()) {
    auto amp = query.find('&', start);
    if (amp == std::string::npos) amp = query.size();
    const std::string kv = query.substr(start, amp - start);
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) {
      return InvalidArgumentError("source URI '" + text + "': query item '" + kv +
                                  "' is not key=value");
    }
    uri.query[kv.substr(0, eq)] = kv.substr(eq + 1);
    start = amp + 1;
  }
  return uri;
}

Status SourceUri::ApplyQuery(SourceOptions* options) const {
  for (const auto& [key, value] : query) {
    if (key == "intrinsics") {
      options->intrinsics = value;
      continue;
    }
    if (key == "colour") {
      options->colour_camera = value;
      continue;
    }
    if (key == "depth") {
      options->depth_folder = value;
      continue;
    }
    if (key == "noise") {
      options->depth_noise = value;
      continue;
    }
    if (key == "width" || key == "height") {
      FR_ASSIGN_OR_RETURN(const std::int64_t n, ParseInteger(key, value, 0, 1 << 20));
      (key == "width" ? options->width : options->height) = static_cast<int>(n);
    } else if (key == "seed") {
      FR_ASSIGN_OR_RETURN(const std::int64_t n, ParseInteger(key, value, 0, 4294967295.0));
      options->seed = static_cast<std::uint32_t>(n);
    } else if (key == "frames") {
      FR_ASSIGN_OR_RETURN(const std::int64_t n, ParseInteger(key, value, 1, 1e15));
      options->synthetic_frames = n;
    } else if (key == "depth_scale" || key == "max_gap_s" || key == "speed" || key == "hfov") {
      FR_ASSIGN_OR_RETURN(const double v, ParseDouble(key, value));
      (key == "depth_scale" ? options->depth_scale
       : key == "max_gap_s" ? options->max_gap_s
       : key == "speed"     ? options->synthetic_speed
                            : options->synthetic_hfov_deg) = v;
    } else {
      return InvalidArgumentError(
          "source URI: unknown query key '" + key +
          "' (known: depth_scale, max_gap_s, intrinsics, width, height, seed, frames, "
          "noise, speed, hfov, colour, depth)");
    }
  }
  return options->Validate();
}

}  // namespace fr
