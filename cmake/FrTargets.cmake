# Shared compile settings for every project target.
add_library(fr_build_flags INTERFACE)
# -Wshadow, -Wnon-virtual-dtor, -Wold-style-cast, -Woverloaded-virtual, -Wcast-qual, -Wpedantic:
# the tree is clean under each (CI builds with FR_WARNINGS_AS_ERRORS=ON). -Wnull-dereference is
# left out: it fires inside Boost.Asio's scheduler once inlined, where -isystem cannot silence it.
target_compile_options(fr_build_flags INTERFACE -Wall -Wextra
  $<$<COMPILE_LANGUAGE:CXX>:-Wshadow -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual
                            -Wcast-qual -Wpedantic>)
if(FR_WARNINGS_AS_ERRORS)
  target_compile_options(fr_build_flags INTERFACE -Werror)
endif()
if(FR_SANITIZE_ADDRESS_UNDEFINED)
  target_compile_options(fr_build_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                                  -fno-sanitize-recover=undefined)
  target_link_options(fr_build_flags INTERFACE -fsanitize=address,undefined)
  # Eigen switches to its own aligned malloc under ASan (__SANITIZE_ADDRESS__), while Debian's
  # PCL was built with plain malloc: memory allocated on one side and freed on the other breaks.
  # glibc's and ASan's malloc both align to 16 bytes on x86_64, so keep Eigen on plain malloc.
  target_compile_definitions(fr_build_flags INTERFACE EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
if(FR_BUILD_FUZZERS)
  # Coverage feedback in every project library the fuzzers exercise, not only in their own
  # translation units; ASan + UBSan catch what the inputs break.
  target_compile_options(fr_build_flags INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                                                  -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(fr_build_flags INTERFACE -fsanitize=address,undefined)
  target_compile_definitions(fr_build_flags INTERFACE EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
if(FR_SANITIZE_THREAD)
  # -Wno-tsan: Boost.Asio's headers use atomic_thread_fence, which GCC warns TSan cannot model.
  target_compile_options(fr_build_flags INTERFACE -fsanitize=thread -fno-omit-frame-pointer
                                                  $<$<CXX_COMPILER_ID:GNU>:-Wno-tsan>)
  target_link_options(fr_build_flags INTERFACE -fsanitize=thread)
endif()
install(TARGETS fr_build_flags EXPORT frTargets)

# fr_add_library(<name> SOURCES ... PUBLIC_DEPS ... PRIVATE_DEPS ...): a component library
# `fr_<name>` with alias `fr::<name>`, public headers under the repository root
# (#include "foveation/acuity.h"), installed under include/fr/ at the same relative path (so an
# installed header includes its neighbours exactly as in the tree) and exported.
function(fr_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(fr_${name} ${ARG_SOURCES})
  add_library(fr::${name} ALIAS fr_${name})
  set_target_properties(fr_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(fr_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                               $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/fr>)
  target_link_libraries(fr_${name} PUBLIC fr_build_flags ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  install(TARGETS fr_${name} EXPORT frTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  file(RELATIVE_PATH header_dir ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fr/${header_dir}
          FILES_MATCHING PATTERN "*.h" PATTERN "internal" EXCLUDE)
endfunction()

function(fr_add_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE fr_build_flags ${ARG_DEPS})
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()
