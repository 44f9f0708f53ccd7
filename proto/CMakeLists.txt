fr_add_library(proto
  SOURCES messages.cc
  PUBLIC_DEPS fr::core)

# libFuzzer target for the message decoder (clang only): build with
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -DFR_BUILD_FUZZERS=ON && ninja -C build-fuzz
option(FR_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
if(FR_BUILD_FUZZERS AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_executable(proto_fuzzer fuzz/proto_fuzzer.cc)
  target_link_libraries(proto_fuzzer PRIVATE fr::proto)
  target_compile_options(proto_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(proto_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
