// The regions of the human visual field by eccentricity (degrees from the line of sight), as
// the thesis partitions it (§2.1, Table 4.1): the named bounds every condition, metric and
// statistic uses, so that "the fovea" means the same 5° in the sampler, the delta map, the
// client's gaze statistics and the benchmark.
#pragma once

namespace fr {

inline constexpr double kFoveaBoundDeg = 5.0;            // fovea: 0 .. 5°
inline constexpr double kParafoveaBoundDeg = 8.0;        // parafovea: 5 .. 8°
inline constexpr double kPerifoveaBoundDeg = 18.0;       // perifovea: 8 .. 18°
inline constexpr double kNearPeripheralBoundDeg = 30.0;  // near peripheral: 18 .. 30°
inline constexpr double kMidPeripheralBoundDeg = 60.0;   // mid peripheral: 30 .. 60°; far beyond

}  // namespace fr
