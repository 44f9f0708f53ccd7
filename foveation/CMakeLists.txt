find_package(nanoflann QUIET)
fr_add_library(foveation
  SOURCES
    acuity.cc
    condition.cc
    foveated_sampler.cc
    gaze_cone_partitioner.cc
    internal/voxel_accumulator.cc
    voxel_grid.cc
    metrics.cc
    quality_ladder.cc
    region_byte_model.cc
  PUBLIC_DEPS fr::core Eigen3::Eigen)
# nanoflann is header-only (Debian: /usr/include/nanoflann.hpp).
