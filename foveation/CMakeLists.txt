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
  PUBLIC_DEPS fr::core Eigen3::Eigen
  # The kd-tree of the quality metrics (header-only; behind KdTree's pimpl, so private).
  PRIVATE_DEPS nanoflann::nanoflann)
