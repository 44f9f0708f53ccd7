// The checks every options struct's Validate() is made of, so that a bad option reads the same
// everywhere: "<name> must be in [lo, hi], got <value>". NaN fails every check.
#pragma once

#include <string>

#include "core/status.h"

namespace fr {

// lo <= value <= hi.
Status RequireInRange(const std::string& name, double value, double lo, double hi);
// value > 0.
Status RequirePositive(const std::string& name, double value);
// value >= 0.
Status RequireNonNegative(const std::string& name, double value);

}  // namespace fr
