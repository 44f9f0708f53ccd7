# Fuzz targets (fuzz_targets.h): a library every build compiles, so that tests/fuzz replays the
# seed corpora through the same code; with FR_BUILD_FUZZERS (clang) one libFuzzer executable per
# target, fuzz_<name>, run as  build-fuzz/fuzz/fuzz_<name> fuzz/corpus/<name>  (scripts/fuzz.sh).
add_library(fr_fuzz_targets STATIC fuzz_targets.cc)
target_link_libraries(fr_fuzz_targets PUBLIC fr_build_flags fr::proto fr::codec fr::sources fr::streaming
                                             fr::user_client)

add_executable(fr_make_fuzz_corpus make_corpus.cc)
target_link_libraries(fr_make_fuzz_corpus PRIVATE fr_build_flags fr::proto fr::codec fr::sources)

if(FR_BUILD_FUZZERS)
  set(targets message_parser:MessageParser raw_decode:RawDecode draco_decode:DracoDecode
              octree_framing:OctreeFraming assembler:Assembler handshake:Handshake
              ply_reader:PlyReader klg_reader:KlgReader open3d_metadata:Open3dMetadata
              client_decode:ClientDecode)
  add_custom_target(fuzzers)
  foreach(pair IN LISTS targets)
    string(REPLACE ":" ";" parts "${pair}")
    list(GET parts 0 name)
    list(GET parts 1 fn)
    add_executable(fuzz_${name} libfuzzer_main.cc)
    target_compile_definitions(fuzz_${name} PRIVATE FR_FUZZ_TARGET=${fn})
    target_link_libraries(fuzz_${name} PRIVATE fr_fuzz_targets)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzzers fuzz_${name})
  endforeach()
endif()
