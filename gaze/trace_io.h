// Gaze trace files. Each parser names the file, line (and column) of what it cannot read.
//
//   CSV   "t, ox, oy, oz, dx, dy, dz[, 16 head pose values row-major]" per line, world frame;
//         '#' comments, blank lines and a header row (a line starting with a letter) skipped.
//   Vive  an HTC Vive Pro Eye SRanipal log (';'-separated, header row; ../shared/gaze): columns
//         time(100ns), eye_valid_L/R, gaze_direct_L/R.x/y/z. The two eyes' directions are
//         averaged (one eye when only one is valid); rows with neither eye valid become invalid
//         samples (blinks); a row repeating the previous direction exactly is a stale sample and
//         is dropped; SRanipal's x-left, y-up frame is mirrored into x-right, y-down head
//         coordinates. A truncated last row (a recording cut mid-write) is ignored. When the
//         log has helmet_rot_x/y/z (and helmet_pos_x/y/z), each sample carries the head pose,
//         converted from Unity's left-handed y-up world (Euler Z, X, Y) to x-right, y-down.
#pragma once

#include <string>

#include "core/status.h"
#include "gaze/trace.h"

namespace fr::gaze {

StatusOr<Trace> LoadGazeCsv(const std::string& path);
StatusOr<Trace> LoadViveGaze(const std::string& path);

}  // namespace fr::gaze
