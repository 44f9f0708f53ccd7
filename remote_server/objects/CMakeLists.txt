# The object layer: detection (OpenCV DNN), geometric segmentation, mask merging, tracking and
# per-object surfel maps.
fr_add_library(objects
  SOURCES
    async_detector.cc
    geometric_segmenter.cc
    mask_merger.cc
    object_detector.cc
    object_maps.cc
    object_pipeline.cc
    object_scene.cc
    object_tracker.cc
  PUBLIC_DEPS fr::reconstruction fr::sources fr::core opencv_core opencv_dnn Threads::Threads
  PRIVATE_DEPS opencv_imgproc)
