fr_add_library(core
  SOURCES status.cc camera_intrinsics.cc camera_geometry.cc files.cc log.cc ply_io.cc parallel_executor.cc validate.cc
          progress_line.cc statistics.cc thread_priority.cc frame_memory.cc
  PUBLIC_DEPS Eigen3::Eigen Boost::headers fmt::fmt Threads::Threads
  PRIVATE_DEPS spdlog::spdlog)
