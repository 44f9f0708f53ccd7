// Saturating 64-bit integer arithmetic, for times and counts that come from a peer: a value
// off the wire may be anything, and a wrapped difference (undefined behaviour for signed
// integers) would turn a huge lie into a plausible small number. Results clamp to the type's
// range instead.
#pragma once

#include <cstdint>
#include <limits>

namespace fr {

inline std::int64_t SaturatingSub(std::int64_t a, std::int64_t b) {
  std::int64_t out;
  if (!__builtin_sub_overflow(a, b, &out)) return out;
  return b < 0 ? std::numeric_limits<std::int64_t>::max()
               : std::numeric_limits<std::int64_t>::min();
}

inline std::int64_t SaturatingAdd(std::int64_t a, std::int64_t b) {
  std::int64_t out;
  if (!__builtin_add_overflow(a, b, &out)) return out;
  return b > 0 ? std::numeric_limits<std::int64_t>::max()
               : std::numeric_limits<std::int64_t>::min();
}

}  // namespace fr
