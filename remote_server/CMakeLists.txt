fr_add_library(remote_server
  SOURCES
    objects/async_detector.cc
    objects/geometric_segmenter.cc
    objects/mask_merger.cc
    objects/object_detector.cc
    objects/object_maps.cc
    objects/object_pipeline.cc
    objects/object_scene.cc
    objects/object_tracker.cc
    reconstruction/frame_pyramid.cc
    reconstruction/frame_to_model_tracker.cc
    reconstruction/opencv_odometry.cc
    reconstruction/reconstruction_run.cc
    reconstruction/surfel_fusion.cc
    reconstruction/surfel_map.cc
    reconstruction/trajectory_metrics.cc
    sources/back_projection.cc
    sources/lens_distortion.cc
    sources/depth_noise.cc
    sources/internal/dataset_io.cc
    sources/klg_log.cc
    sources/open3d_source.cc
    sources/openni2_source.cc
    sources/rgbd_frame.cc
    sources/seven_scenes_source.cc
    sources/source_factory.cc
    sources/source_player.cc
    sources/source_uri.cc
    sources/synthetic_scene.cc
    sources/synthetic_source.cc
    sources/tum_layout_source.cc
    sources/tum_layout_writer.cc
    streaming/admission.cc
    streaming/connection.cc
    streaming/delta_frame_builder.cc
    streaming/delta_map.cc
    streaming/frame_encoder.cc
    streaming/map_blocks.cc
    streaming/rate_controller.cc
    streaming/scene_producer.cc
    streaming/session.cc
    streaming/stream_server.cc
  PUBLIC_DEPS fr::core fr::proto fr::codec fr::foveation fr::net Boost::headers opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads
  PRIVATE_DEPS ZLIB::ZLIB opencv_rgbd opencv_dnn nlohmann_json::nlohmann_json)
if(OPENNI2_FOUND)
  target_link_libraries(fr_remote_server PRIVATE PkgConfig::OPENNI2)
  target_compile_definitions(fr_remote_server PRIVATE FR_HAVE_OPENNI2=1)
  message(STATUS "OpenNI2 found: openni2 sources enabled")
else()
  message(STATUS "OpenNI2 not found: openni2 sources report 'no OpenNI2 support'")
endif()

fr_add_executable(rgbd_log
  SOURCES tools/rgbd_log_main.cc tools/source_cli.cc
  DEPS fr::remote_server CLI11::CLI11 nlohmann_json::nlohmann_json)

fr_add_executable(remote_server
  SOURCES remote_server_main.cc tools/source_cli.cc
  DEPS fr::remote_server CLI11::CLI11 nlohmann_json::nlohmann_json)
