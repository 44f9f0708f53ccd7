// Creating output directories without exceptions: the one place the project turns a
// filesystem error into a Status naming the directory and what it was for.
#pragma once

#include <string>

#include "core/status.h"

namespace fr {

// Creates `dir` and its parents (nothing to do when it exists or is empty). The error reads
// "<what> <dir>: <reason>", e.g. "--save-ply out/a: Permission denied".
Status MakeDirectories(const std::string& dir, const std::string& what);

}  // namespace fr
