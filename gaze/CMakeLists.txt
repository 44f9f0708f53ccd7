# Gaze: traces and their parsers, the client's gaze sources, eye-movement events and prediction.
fr_add_library(gaze
  SOURCES
    angles.cc
    event_detector.cc
    eye_pair.cc
    gaze_predictor.cc
    gaze_source.cc
    trace.cc
    trace_io.cc
  PUBLIC_DEPS fr::core Eigen3::Eigen)
