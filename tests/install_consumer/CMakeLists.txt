# A find_package(fr) consumer of the installed package (tests/install_consumer/run.sh builds it
# against a fresh install): every installed public header compiles on its own, in a translation
# unit of its own, and a program links every component library.
cmake_minimum_required(VERSION 3.22)
project(fr_install_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(fr REQUIRED)

file(GLOB_RECURSE headers RELATIVE "${FR_INCLUDE_ROOT}" "${FR_INCLUDE_ROOT}/*.h")
if(NOT headers)
  message(FATAL_ERROR "no headers installed under ${FR_INCLUDE_ROOT}")
endif()
set(sources)
foreach(header IN LISTS headers)
  string(MAKE_C_IDENTIFIER "${header}" id)
  set(tu "${CMAKE_CURRENT_BINARY_DIR}/headers/${id}.cc")
  file(WRITE "${tu}.new" "#include \"${header}\"  // must compile on its own\n")
  file(COPY_FILE "${tu}.new" "${tu}" ONLY_IF_DIFFERENT)
  list(APPEND sources "${tu}")
endforeach()
list(LENGTH headers header_count)
message(STATUS "fr consumer: ${header_count} installed headers, one translation unit each")
add_library(each_header OBJECT ${sources})
target_link_libraries(each_header PRIVATE fr::remote_server fr::user_client fr::gaze fr::bench_lib
                                          fr::link_emulator)

add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE fr::streaming fr::user_client)
