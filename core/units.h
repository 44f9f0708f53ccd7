// Degrees and radians: the one conversion of the project. Options, traces and tables speak
// degrees (eccentricity, MAR, field of view); the trigonometry speaks radians.
#pragma once

namespace fr {

inline constexpr double kPi = 3.14159265358979323846;

template <typename T>
constexpr T DegToRad(T degrees) {
  return degrees * static_cast<T>(kPi / 180.0);
}
template <typename T>
constexpr T RadToDeg(T radians) {
  return radians * static_cast<T>(180.0 / kPi);
}

}  // namespace fr
