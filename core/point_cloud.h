// PointCloud: the coloured point set that flows from reconstruction through foveation to the codec.
//
// Invariants: structure of arrays; colours_rgb.size() == positions.size(); normals and radii are
// either empty or of the same size. Positions are metres in the frame the producer states (world
// frame for streamed scenes). Colours are 8-bit RGB.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace fr {

using Rgb8 = std::array<std::uint8_t, 3>;

struct PointCloud {
  std::vector<Eigen::Vector3f> positions;  // metres
  std::vector<Rgb8> colours_rgb;
  std::vector<Eigen::Vector3f> normals;  // unit, or empty
  std::vector<float> radii_m;            // splat / surfel radius in metres, or empty

  std::size_t size() const { return positions.size(); }
  bool empty() const { return positions.empty(); }
  bool has_normals() const { return !normals.empty(); }
  bool has_radii() const { return !radii_m.empty(); }

  void clear() {
    positions.clear();
    colours_rgb.clear();
    normals.clear();
    radii_m.clear();
  }
  void reserve(std::size_t n) {
    positions.reserve(n);
    colours_rgb.reserve(n);
  }
  // True when every attribute array agrees with positions in size.
  bool IsConsistent() const {
    return colours_rgb.size() == positions.size() &&
           (normals.empty() || normals.size() == positions.size()) &&
           (radii_m.empty() || radii_m.size() == positions.size());
  }
};

}  // namespace fr
