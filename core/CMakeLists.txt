fr_add_library(core
  SOURCES status.cc camera_intrinsics.cc ply_io.cc parallel_executor.cc progress_line.cc
  PUBLIC_DEPS Eigen3::Eigen Threads::Threads)
