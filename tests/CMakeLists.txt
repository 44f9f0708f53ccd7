find_package(GTest REQUIRED)
include(GoogleTest)

# Real data beside the project (../shared/datasets); tests that need it skip when it is absent.
set(FR_DATASETS_DIR "${PROJECT_SOURCE_DIR}/../shared/datasets" CACHE PATH "Real RGB-D datasets")

add_library(fr_test_support STATIC support/test_support.cc)
target_include_directories(fr_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(fr_test_support PUBLIC fr_build_flags fr::core GTest::gtest)
add_library(fr_net_test_support STATIC support/net_test_support.cc)
target_link_libraries(fr_net_test_support PUBLIC fr_test_support fr::proto Boost::headers
                                                 OpenSSL::SSL OpenSSL::Crypto)
target_compile_definitions(fr_test_support PRIVATE FR_DATASETS_DIR="${FR_DATASETS_DIR}")

# fr_add_test(<name> SOURCES ... DEPS ... [ENV var=value...]): one gtest binary per component.
function(fr_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;ENV" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE fr_build_flags fr_test_support GTest::gtest_main ${ARG_DEPS})
  # One ENVIRONMENT value only: gtest_discover_tests splits a list into separate properties.
  if(ARG_ENV)
    set(env "${ARG_ENV}")
  else()
    set(env "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/tests/lsan.supp")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ENVIRONMENT "${env}")
endfunction()

fr_add_test(core_test
  SOURCES core/status_test.cc core/camera_intrinsics_test.cc core/ply_io_test.cc
          core/progress_line_test.cc core/statistics_test.cc core/parallel_executor_test.cc
          core/thread_priority_test.cc core/frame_memory_test.cc core/splitmix64_test.cc
          core/hot_path_math_test.cc core/limited_log_test.cc
  DEPS fr::core)
# OpenNI2's drivers are dlopen'ed plugins that leak at shutdown and are unloaded before
# LeakSanitizer reports, so their frames cannot be suppressed by name: no leak check here.
fr_add_test(openni2_test
  SOURCES sources/openni2_source_test.cc
  DEPS fr::sources
  ENV ASAN_OPTIONS=detect_leaks=0)
fr_add_test(sources_test
  SOURCES sources/source_uri_test.cc sources/dataset_readers_test.cc sources/klg_log_test.cc
          sources/synthetic_scene_test.cc sources/bad_input_test.cc sources/tum_association_test.cc
          sources/folder_layouts_test.cc sources/depth_noise_test.cc
          sources/options_test.cc sources/colour_registration_test.cc
  DEPS fr::sources)
fr_add_test(foveation_test
  SOURCES foveation/acuity_condition_test.cc foveation/gaze_cone_partitioner_test.cc
          foveation/foveated_sampler_test.cc foveation/metrics_test.cc foveation/options_test.cc
  DEPS fr::foveation fr::sources)
fr_add_test(codec_test
  SOURCES codec/region_codec_test.cc
  DEPS fr::codec fr::foveation)
fr_add_test(proto_test SOURCES proto/messages_test.cc DEPS fr::proto)
fr_add_test(fuzz_corpus_test SOURCES fuzz/fuzz_corpus_test.cc DEPS fr_fuzz_targets)
target_compile_definitions(fuzz_corpus_test PRIVATE FR_FUZZ_CORPUS_DIR="${PROJECT_SOURCE_DIR}/fuzz/corpus")
fr_add_test(rate_control_test
  SOURCES streaming/rate_controller_test.cc streaming/options_test.cc
  DEPS fr::streaming)
fr_add_test(streaming_test
  SOURCES integration/streaming_test.cc
  DEPS fr::streaming fr::user_client)
fr_add_test(hardening_test
  SOURCES integration/hardening_test.cc streaming/connection_test.cc net/address_test.cc
          streaming/connection_ledger_test.cc
  DEPS fr::streaming fr::user_client fr_net_test_support)
# Mesa's GLX driver is dlopen'ed and unloaded before LeakSanitizer reports, so its allocations
# show from an unknown module and cannot be suppressed by name: no leak check here (the other
# tests check the project's own code).
fr_add_test(window_test
  SOURCES integration/window_test.cc
  DEPS fr::streaming fr::user_client
  ENV ASAN_OPTIONS=detect_leaks=0)
fr_add_test(link_test
  SOURCES integration/link_test.cc
  DEPS fr::streaming fr::user_client fr::link_emulator)
fr_add_test(tls_test
  SOURCES integration/tls_test.cc
  DEPS fr::streaming fr::user_client fr_net_test_support)
target_compile_definitions(tls_test PRIVATE FR_USER_CLIENT_BINARY="$<TARGET_FILE:user_client>")
add_dependencies(tls_test user_client)
fr_add_test(bench_test
  SOURCES bench/options_test.cc bench/fr_bench_test.cc bench/gaze_eval_test.cc
          bench/render_eval_test.cc bench/render_truth_test.cc bench/many_clients_test.cc
  DEPS fr::bench_lib)
target_compile_definitions(bench_test PRIVATE FR_GAZE_EVAL_BINARY="$<TARGET_FILE:fr_gaze_eval>")
add_dependencies(bench_test fr_gaze_eval)
fr_add_test(soak_test SOURCES bench/soak_test.cc DEPS fr::bench_lib)
target_compile_definitions(soak_test PRIVATE
  FR_REMOTE_SERVER_BINARY="$<TARGET_FILE:remote_server>" FR_USER_CLIENT_BINARY="$<TARGET_FILE:user_client>")
add_dependencies(soak_test remote_server user_client)
fr_add_test(objects_test
  SOURCES objects/objects_test.cc objects/options_test.cc
  DEPS fr::objects fr::streaming)
fr_add_test(reconstruction_test
  SOURCES reconstruction/reconstruction_test.cc reconstruction/options_test.cc
          reconstruction/lens_distortion_test.cc reconstruction/relocalisation_test.cc
          reconstruction/feature_odometry_test.cc
  DEPS fr::reconstruction fr::foveation)
fr_add_test(gaze_test
  SOURCES gaze/trace_io_test.cc gaze/event_detector_test.cc gaze/gaze_predictor_test.cc
          gaze/eye_loss_test.cc
          gaze/options_test.cc
  DEPS fr::gaze)
fr_add_test(client_test SOURCES client/window_controls_test.cc client/video_recorder_test.cc
  client/point_renderer_math_test.cc client/options_test.cc client/cpu_splatter_test.cc
  client/gap_fill_test.cc
  client/decoder_pool_test.cc
  DEPS fr::user_client fr_test_support)
fr_add_test(delta_map_test
  SOURCES streaming/delta_map_test.cc
  DEPS fr::streaming fr::user_client)

# The installed package as a consumer sees it: find_package(fr), every public header compiled in
# a translation unit of its own, a program linking the libraries. Release builds only (the
# sanitizer legs build the same headers).
if(NOT FR_SANITIZE_ADDRESS_UNDEFINED AND NOT FR_SANITIZE_THREAD AND NOT FR_BUILD_FUZZERS)
  add_test(NAME InstallConsumerTest.EveryInstalledHeaderCompilesAloneAndTheLibrariesLink
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer/run.sh ${PROJECT_BINARY_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/install_consumer)
  set_tests_properties(InstallConsumerTest.EveryInstalledHeaderCompilesAloneAndTheLibrariesLink
                       PROPERTIES TIMEOUT 1200 RUN_SERIAL TRUE)
endif()
