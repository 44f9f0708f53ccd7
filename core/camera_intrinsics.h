// Pinhole intrinsics with Brown–Conrady distortion (k1, k2, p1, p2), pixels.
#pragma once

#include <string>

#include "core/status.h"

namespace fr {

struct CameraIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 525.0;
  double fy = 525.0;
  double cx = 319.5;
  double cy = 239.5;
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0;

  bool HasDistortion() const { return k1 != 0.0 || k2 != 0.0 || p1 != 0.0 || p2 != 0.0; }
  // Rejects non-positive focal lengths or image sizes and principal points outside the image.
  Status Validate() const;
  std::string ToString() const;
};

// Same image size, pinhole and lens terms (the test for reusing a table built for one camera).
bool SameCamera(const CameraIntrinsics& a, const CameraIntrinsics& b);

// Named presets. "icl" = ICL-NUIM renders (481.2, 480, 319.5, 239.5); "tum" = the TUM RGB-D
// ROS default (525, 525, 319.5, 239.5); "fr1", "fr2", "fr3" = the TUM Freiburg calibrations;
// "7scenes" = Kinect v1 as shipped with 7-Scenes (585, 585, 320, 240).
StatusOr<CameraIntrinsics> IntrinsicsPreset(const std::string& name);

// Parses "fx,fy,cx,cy[,k1,k2,p1,p2]" (commas or spaces) for a width x height image.
StatusOr<CameraIntrinsics> ParseIntrinsicsValues(const std::string& text, int width = 640,
                                                 int height = 480);

}  // namespace fr
