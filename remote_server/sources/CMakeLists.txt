# RGB-D sources: dataset readers and writers, the synthetic scene, OpenNI2, the lens model's
# frame undistorter, back-projection and the depth noise model.
fr_add_library(sources
  SOURCES
    back_projection.cc
    colour_registration.cc
    dataset_io.cc
    depth_noise.cc
    klg_log.cc
    lens_distortion.cc
    noisy_depth_source.cc
    open3d_source.cc
    openni2_source.cc
    rgbd_frame.cc
    seven_scenes_source.cc
    source_factory.cc
    source_player.cc
    source_uri.cc
    synthetic_scene.cc
    synthetic_source.cc
    tum_layout_source.cc
    tum_layout_writer.cc
  PUBLIC_DEPS fr::core Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads
  PRIVATE_DEPS ZLIB::ZLIB nlohmann_json::nlohmann_json)
if(OPENNI2_FOUND)
  target_link_libraries(fr_sources PRIVATE PkgConfig::OPENNI2)
  target_compile_definitions(fr_sources PRIVATE FR_HAVE_OPENNI2=1)
  message(STATUS "OpenNI2 found: openni2 sources enabled")
else()
  message(STATUS "OpenNI2 not found: openni2 sources report 'no OpenNI2 support'")
endif()
