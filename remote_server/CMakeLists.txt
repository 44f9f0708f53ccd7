# The remote server's four components, each its own library, layered one way:
#   fr::sources  <-  fr::reconstruction  <-  fr::objects  <-  fr::streaming
# and the two mains on top. fr::remote_server is the umbrella a consumer links for all four.
add_subdirectory(sources)
add_subdirectory(reconstruction)
add_subdirectory(objects)
add_subdirectory(streaming)

add_library(fr_remote_server INTERFACE)
add_library(fr::remote_server ALIAS fr_remote_server)
set_target_properties(fr_remote_server PROPERTIES EXPORT_NAME remote_server)
target_link_libraries(fr_remote_server INTERFACE fr::sources fr::reconstruction fr::objects
                                                 fr::streaming)
install(TARGETS fr_remote_server EXPORT frTargets)

fr_add_executable(rgbd_log
  SOURCES tools/rgbd_log_main.cc tools/source_cli.cc tools/rgbd_log/common.cc tools/rgbd_log/info.cc
          tools/rgbd_log/convert.cc tools/rgbd_log/cloud.cc tools/rgbd_log/fuse.cc
          tools/rgbd_log/objects.cc tools/rgbd_log/ate.cc
  DEPS fr::objects CLI11::CLI11 nlohmann_json::nlohmann_json)

fr_add_executable(remote_server
  SOURCES remote_server_main.cc tools/source_cli.cc
  DEPS fr::streaming CLI11::CLI11 nlohmann_json::nlohmann_json)
