# Surfel fusion with frame-to-model tracking, the OpenCV odometry baseline, trajectory metrics.
fr_add_library(reconstruction
  SOURCES
    feature_odometry.cc
    fern_keyframes.cc
    frame_pyramid.cc
    frame_to_model_tracker.cc
    opencv_odometry.cc
    reconstruction_run.cc
    surfel_fusion.cc
    surfel_map.cc
    trajectory_metrics.cc
  PUBLIC_DEPS fr::sources fr::core Eigen3::Eigen opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_rgbd opencv_features2d opencv_calib3d)
