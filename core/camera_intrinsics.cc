#include "core/camera_intrinsics.h"

#include <cmath>
#include <sstream>
#include <vector>

namespace fr {

Status CameraIntrinsics::Validate() const {
  if (width <= 0 || height <= 0) {
    return InvalidArgumentError("intrinsics: image size must be positive, got " +
                                std::to_string(width) + "x" + std::to_string(height));
  }
  if (!(fx > 0.0) || !(fy > 0.0)) {
    return InvalidArgumentError("intrinsics: fx and fy must be > 0, got fx=" + std::to_string(fx) +
                                " fy=" + std::to_string(fy));
  }
  if (!(cx >= 0.0 && cx <= width && cy >= 0.0 && cy <= height)) {  // (NaN fails too)
    return InvalidArgumentError("intrinsics: principal point (" + std::to_string(cx) + ", " +
                                std::to_string(cy) + ") lies outside the image");
  }
  if (!std::isfinite(k1) || !std::isfinite(k2) || !std::isfinite(p1) || !std::isfinite(p2)) {
    return InvalidArgumentError(
        "intrinsics: distortion coefficients (k1, k2, p1, p2) must be "
        "finite");
  }
  return Status::Ok();
}

bool SameCamera(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
         a.cx == b.cx && a.cy == b.cy && a.k1 == b.k1 && a.k2 == b.k2 && a.p1 == b.p1 &&
         a.p2 == b.p2;
}

std::string CameraIntrinsics::ToString() const {
  std::ostringstream os;
  os << width << "x" << height << " fx=" << fx << " fy=" << fy << " cx=" << cx << " cy=" << cy;
  if (HasDistortion()) os << " k1=" << k1 << " k2=" << k2 << " p1=" << p1 << " p2=" << p2;
  return os.str();
}

StatusOr<CameraIntrinsics> IntrinsicsPreset(const std::string& name) {
  CameraIntrinsics k;
  if (name == "icl") {
    k.fx = 481.2, k.fy = 480.0, k.cx = 319.5, k.cy = 239.5;
  } else if (name == "tum" || name == "primesense") {  // Open3D's PrimeSenseDefault too
    k.fx = 525.0, k.fy = 525.0, k.cx = 319.5, k.cy = 239.5;
  } else if (name == "fr1") {
    k.fx = 517.3, k.fy = 516.5, k.cx = 318.6, k.cy = 255.3;
    k.k1 = 0.2624, k.k2 = -0.9531, k.p1 = -0.0054, k.p2 = 0.0026;
  } else if (name == "fr2") {
    k.fx = 520.9, k.fy = 521.0, k.cx = 325.1, k.cy = 249.7;
    k.k1 = 0.2312, k.k2 = -0.7849, k.p1 = -0.0033, k.p2 = -0.0001;
  } else if (name == "fr3") {
    k.fx = 535.4, k.fy = 539.2, k.cx = 320.1, k.cy = 247.6;
  } else if (name == "7scenes") {
    k.fx = 585.0, k.fy = 585.0, k.cx = 320.0, k.cy = 240.0;
  } else {
    return InvalidArgumentError("unknown intrinsics preset '" + name +
                                "' (known: icl, tum, primesense, fr1, fr2, fr3, 7scenes)");
  }
  return k;
}

StatusOr<CameraIntrinsics> ParseIntrinsicsValues(const std::string& text, int width, int height) {
  std::string spaced = text;
  for (char& c : spaced) {
    if (c == ',') c = ' ';
  }
  std::istringstream is(spaced);
  std::vector<double> v;
  std::string token;
  while (is >> token) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(token, &used));
      if (used != token.size()) throw std::invalid_argument(token);
    } catch (const std::exception&) {
      return MalformedError("intrinsics: '" + token + "' is not a number in '" + text + "'");
    }
  }
  if (v.size() != 4 && v.size() != 8) {
    return MalformedError("intrinsics: expected 4 (fx fy cx cy) or 8 (+ k1 k2 p1 p2) values, got " +
                          std::to_string(v.size()) + " in '" + text + "'");
  }
  CameraIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = v[0], k.fy = v[1], k.cx = v[2], k.cy = v[3];
  if (v.size() == 8) k.k1 = v[4], k.k2 = v[5], k.p1 = v[6], k.p2 = v[7];
  FR_RETURN_IF_ERROR(k.Validate());
  return k;
}

}  // namespace fr
