// Eye losses written into a binocular tracker's log, the way real trackers lose an eye: one eye
// invalid throughout (glasses, a drooping lid, a calibration lost on one side) and, on the other
// eye, blinks, dropouts of 100–800 ms and single-sample flickers. The rows keep their times;
// a lost eye's validity becomes 8 or 25 (SRanipal: openness or origin only, no direction) and
// its direction zeros or the last one repeated (trackers do both). Used to test that invalid
// and one-eyed samples are handled one way everywhere (docs/gaze.md §1) on recordings made
// from the shared binocular ones. No I/O.
#pragma once

#include <cstdint>
#include <string>

#include "core/status.h"

namespace fr::bench {

struct EyeMaskOptions {
  enum class Eye { kNone, kLeft, kRight } lost_throughout = Eye::kRight;
  // Per second of recording, on the other eye: blinks of 100–300 ms, dropouts of 100–800 ms;
  // and the probability of a single lost sample.
  double blinks_per_s = 0.25;
  double dropouts_per_s = 0.35;
  double flicker_probability = 0.1;
  std::uint64_t seed = 1;
};

struct MaskedLog {
  std::string text;
  double lost_fraction = 0;  // of the other eye's rows
};

// `log`: an SRanipal CSV (';'-separated, header row with time(100ns), eye_valid_L/R,
// gaze_direct_L/R.x/y/z). Errors name `name` and the missing column.
StatusOr<MaskedLog> MaskViveLog(const std::string& log, const EyeMaskOptions& options,
                                const std::string& name);

}  // namespace fr::bench
