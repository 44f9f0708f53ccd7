# fr_bench: the thesis' experiment tables over the real server and client code.
fr_add_library(bench_lib SOURCES experiment.cc report.cc soak.cc gaze_eval.cc gaze_masking.cc render_eval.cc
  render_truth.cc render_quality.cc many_clients.cc
  PUBLIC_DEPS fr::streaming fr::user_client fr::gaze fr::foveation fr::link_emulator nlohmann_json::nlohmann_json
  PRIVATE_DEPS opencv_quality)
fr_add_executable(fr_bench SOURCES fr_bench_main.cc DEPS fr::bench_lib CLI11::CLI11)
fr_add_executable(fr_soak SOURCES soak_main.cc DEPS fr::bench_lib CLI11::CLI11)
fr_add_executable(fr_gaze_eval SOURCES gaze_eval_main.cc DEPS fr::bench_lib CLI11::CLI11)
fr_add_executable(fr_render_eval SOURCES render_eval_main.cc DEPS fr::bench_lib CLI11::CLI11)

if(NOT FR_BUILD_BENCH)
  return()
endif()
find_package(benchmark REQUIRED)
set(FR_DATASETS_DIR "${PROJECT_SOURCE_DIR}/../shared/datasets" CACHE PATH "Real RGB-D datasets")

add_executable(foveation_bench foveation_bench.cc)
target_link_libraries(foveation_bench PRIVATE fr_build_flags fr::foveation fr::codec fr::objects fr::streaming
                                              benchmark::benchmark)
target_compile_definitions(foveation_bench PRIVATE FR_DATASETS_DIR="${FR_DATASETS_DIR}")
add_executable(reconstruction_bench reconstruction_bench.cc)
target_link_libraries(reconstruction_bench PRIVATE fr_build_flags fr::reconstruction
                                                   benchmark::benchmark)
target_compile_definitions(reconstruction_bench PRIVATE FR_DATASETS_DIR="${FR_DATASETS_DIR}")
if(PCL_FOUND)
  target_compile_definitions(foveation_bench PRIVATE FR_HAVE_PCL=1)
  target_include_directories(foveation_bench SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(foveation_bench PRIVATE ${PCL_LIBRARIES})
endif()
add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE fr_build_flags fr::streaming fr::user_client
                                           benchmark::benchmark)
target_compile_definitions(render_bench PRIVATE FR_DATASETS_DIR="${FR_DATASETS_DIR}")
