cmake_minimum_required(VERSION 3.22)
# C is enabled as well as C++ because PCL's config (through VTK/MPI) probes the C compiler.
project(foveated_remote VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(FR_BUILD_TESTS "Build the GoogleTest suite" ON)
option(FR_BUILD_BENCH "Build the benchmarks (Google Benchmark and fr_bench)" ON)
option(FR_SANITIZE_ADDRESS_UNDEFINED "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FR_SANITIZE_THREAD "Build with ThreadSanitizer" OFF)
option(FR_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(FR_BUILD_FUZZERS "Build the libFuzzer targets (clang; instruments every project library)" OFF)
if(FR_BUILD_FUZZERS AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "FR_BUILD_FUZZERS needs clang: CC=clang CXX=clang++ cmake ...")
endif()

if(FR_SANITIZE_ADDRESS_UNDEFINED AND FR_SANITIZE_THREAD)
  message(FATAL_ERROR "FR_SANITIZE_ADDRESS_UNDEFINED and FR_SANITIZE_THREAD are exclusive")
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

include(GNUInstallDirs)
include(cmake/FrTargets.cmake)

# --- dependencies (Debian bookworm packages; scripts/install-deps.sh installs them) ---
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs rgbd dnn features2d calib3d quality)
find_package(ZLIB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENNI2 IMPORTED_TARGET libopenni2)
find_package(draco REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(OpenSSL 1.1 REQUIRED)
find_package(fmt 9 REQUIRED)
find_package(spdlog 1.10 REQUIRED)
find_package(nanoflann 1.4 REQUIRED)
# PCL only for the octree comparison codec and the VoxelGrid benchmark baseline.
find_package(PCL 1.12 QUIET COMPONENTS common io octree filters)

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(net)
add_subdirectory(codec)
add_subdirectory(foveation)
add_subdirectory(gaze)
add_subdirectory(remote_server)
add_subdirectory(user_client)
# bench/ always builds fr_bench (its library is tested); FR_BUILD_BENCH adds the Google
# Benchmark micro-benchmarks.
add_subdirectory(bench)
add_subdirectory(fuzz)
if(FR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# --- install: binaries, libraries, headers and a CMake package config ---
include(CMakePackageConfigHelpers)
install(EXPORT frTargets NAMESPACE fr:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fr)
set(FR_INCLUDE_ROOT ${CMAKE_INSTALL_INCLUDEDIR}/fr)
configure_package_config_file(cmake/frConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/frConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fr PATH_VARS FR_INCLUDE_ROOT)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/frConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/frConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/frConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fr)
