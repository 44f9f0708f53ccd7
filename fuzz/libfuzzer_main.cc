// libFuzzer entry point for one target of fuzz_targets.h, chosen at compile time
// (-DFR_FUZZ_TARGET=MessageParser etc.; fuzz/CMakeLists.txt builds one executable per target).
#include <cstddef>
#include <cstdint>

#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)fr::fuzz::FR_FUZZ_TARGET(data, size);
  return 0;
}
