pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(glfw3 3.3 REQUIRED)

fr_add_library(user_client
  SOURCES
    client_app.cc
    client_session.cc
    block_map.cc
    client_stats.cc
    decoder_pool.cc
    frame_assembler.cc
    video_recorder.cc
    window_controls.cc
    render/gaze_overlay.cc
    render/gl_api.cc
    render/glfw_context.cc
    render/osmesa_context.cc
    render/point_renderer.cc
    render/view_culler.cc
    render/cpu_splatter.cc
    render/gap_fill.cc
    render/render_context.cc
  PUBLIC_DEPS fr::core fr::proto fr::codec fr::net fr::gaze Boost::headers nlohmann_json::nlohmann_json
              opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
              Threads::Threads
  PRIVATE_DEPS PkgConfig::OSMESA glfw)

fr_add_executable(user_client
  SOURCES user_client_main.cc
  DEPS fr::user_client CLI11::CLI11)
