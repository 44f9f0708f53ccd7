fr_add_library(codec
  SOURCES
    region_codec.cc
    internal/draco_codec.cc
    internal/pcl_octree_codec.cc
    internal/raw_codec.cc
  PUBLIC_DEPS fr::core
  PRIVATE_DEPS draco::draco ZLIB::ZLIB)
if(PCL_FOUND)
  target_compile_definitions(fr_codec PRIVATE FR_HAVE_PCL=1)
  target_include_directories(fr_codec SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(fr_codec PRIVATE ${PCL_LIBRARIES})
endif()
