# Fuzzing of the MGF loader (scene module).
# - fuzz_mgf_replay: the harness linked with a small driver that replays
#   tests/fuzz/corpus and examples/scenes; always built, run by ctest.
# - fuzz_mgf: the libFuzzer binary, with -DQMCGI_BUILD_FUZZERS=ON and clang
#   (tests/fuzz/run-fuzz.sh configures such a build and runs a bounded
#   session from the corpus).

# Fuzzing of the Radiance picture reader (image module): fuzz_hdr_replay
# replays tests/fuzz/corpus_hdr under ctest; fuzz_hdr is the libFuzzer
# binary (QMCGI_BUILD_FUZZERS, declared below, given on the command line).
if("image" IN_LIST QMCGI_BUILT_MODULES)
  add_executable(fuzz_hdr_replay fuzz_hdr.c replay.c)
  target_link_libraries(fuzz_hdr_replay PRIVATE qmcgi_static)
  add_test(NAME fuzz_hdr_replay
    COMMAND fuzz_hdr_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus_hdr)
  if(QMCGI_BUILD_FUZZERS AND CMAKE_C_COMPILER_ID MATCHES "Clang")
    add_executable(fuzz_hdr fuzz_hdr.c)
    target_link_libraries(fuzz_hdr PRIVATE qmcgi_static)
    target_compile_options(fuzz_hdr PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_hdr PRIVATE -fsanitize=fuzzer)
  endif()
endif()

# Fuzzing of the photon-map file reader (photonmap module):
# fuzz_photonmap_replay replays tests/fuzz/corpus_photonmap under ctest;
# fuzz_photonmap is the libFuzzer binary. photonmap_corpus wrote that
# corpus (photonmap_corpus DIR), with the library's own writer.
if("photonmap" IN_LIST QMCGI_BUILT_MODULES)
  add_executable(fuzz_photonmap_replay fuzz_photonmap.c replay.c)
  target_link_libraries(fuzz_photonmap_replay PRIVATE qmcgi_static)
  add_test(NAME fuzz_photonmap_replay
    COMMAND fuzz_photonmap_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus_photonmap)
  add_executable(photonmap_corpus photonmap_corpus.c)
  target_link_libraries(photonmap_corpus PRIVATE qmcgi_static)
  if(QMCGI_BUILD_FUZZERS AND CMAKE_C_COMPILER_ID MATCHES "Clang")
    add_executable(fuzz_photonmap fuzz_photonmap.c)
    target_link_libraries(fuzz_photonmap PRIVATE qmcgi_static)
    target_compile_options(fuzz_photonmap PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_photonmap PRIVATE -fsanitize=fuzzer)
  endif()
endif()

if(NOT "scene" IN_LIST QMCGI_BUILT_MODULES)
  return()
endif()

add_executable(fuzz_mgf_replay fuzz_mgf.c replay.c)
target_link_libraries(fuzz_mgf_replay PRIVATE qmcgi_static)
add_test(NAME fuzz_mgf_replay
  COMMAND fuzz_mgf_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus
          ${PROJECT_SOURCE_DIR}/examples/scenes)

option(QMCGI_BUILD_FUZZERS "Build the libFuzzer harnesses (clang)" OFF)
if(QMCGI_BUILD_FUZZERS)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "qmcgi: QMCGI_BUILD_FUZZERS needs clang")
  endif()
  add_executable(fuzz_mgf fuzz_mgf.c)
  target_link_libraries(fuzz_mgf PRIVATE qmcgi_static)
  target_compile_options(fuzz_mgf PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_mgf PRIVATE -fsanitize=fuzzer)
endif()
