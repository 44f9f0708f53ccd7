// SplitMix64 (Steele, Lea & Flood, "Fast splittable pseudorandom number generators", OOPSLA
// 2014) as a standard uniform random bit generator, with streams chosen by (key, counter): the
// n-th stream of a key starts at the generator's n-th output for that key. Image noise keyed by
// (seed, frame, pixel) then depends on no other pixel, so rows can be made on any number of
// threads with the same result. Not for cryptography.
#pragma once

#include <cstdint>
#include <limits>

namespace fr {

class SplitMix64 {
 public:
  using result_type = std::uint64_t;
  explicit SplitMix64(std::uint64_t state) : state_(state) {}
  // The generator seeded with Finalise(key + (n + 1)·γ): streams for n = 0, 1, 2, ... of a key.
  static SplitMix64 Stream(std::uint64_t key, std::uint64_t n) {
    return SplitMix64(Finalise(key + (n + 1) * kGamma));
  }
  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return std::numeric_limits<result_type>::max(); }
  result_type operator()() {
    state_ += kGamma;
    return Finalise(state_);
  }
  // The output function (a variant of MurmurHash3's 64-bit finaliser).
  static std::uint64_t Finalise(std::uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }

 private:
  static constexpr std::uint64_t kGamma = 0x9e3779b97f4a7c15ull;  // 2^64 / golden ratio, odd
  std::uint64_t state_;
};

}  // namespace fr
