# One libFuzzer harness per parser, tests/fuzz/fuzz_<parser>.c:
# - fuzz_<parser>_replay: the harness linked with a small driver (replay.c)
#   that replays its corpus without libFuzzer; always built, run by ctest.
# - fuzz_<parser>: the libFuzzer binary, with -DQMCGI_BUILD_FUZZERS=ON and
#   clang (tests/fuzz/run-fuzz.sh configures such a build and runs bounded
#   sessions from the corpora).
# Harnesses: mgf (scene: tests/fuzz/corpus and examples/scenes), hdr
# (image: corpus_hdr), photonmap (photonmap: corpus_photonmap, written by
# photonmap_corpus DIR with the library's own writer), obj (scene:
# corpus_obj, OBJ text, a NUL byte, MTL text), ply (scene: corpus_ply) and
# pfm (image: corpus_pfm).

option(QMCGI_BUILD_FUZZERS "Build the libFuzzer harnesses (clang)" OFF)
if(QMCGI_BUILD_FUZZERS AND NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "qmcgi: QMCGI_BUILD_FUZZERS needs clang")
endif()

# qmc_fuzz_harness(NAME MODULE CORPUS...)
function(qmc_fuzz_harness name module)
  if(NOT "${module}" IN_LIST QMCGI_BUILT_MODULES)
    return()
  endif()
  add_executable(fuzz_${name}_replay fuzz_${name}.c replay.c)
  target_link_libraries(fuzz_${name}_replay PRIVATE qmcgi_static)
  add_test(NAME fuzz_${name}_replay COMMAND fuzz_${name}_replay ${ARGN})
  if(QMCGI_BUILD_FUZZERS)
    add_executable(fuzz_${name} fuzz_${name}.c)
    target_link_libraries(fuzz_${name} PRIVATE qmcgi_static)
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endif()
endfunction()

set(_c ${CMAKE_CURRENT_SOURCE_DIR})
qmc_fuzz_harness(mgf scene ${_c}/corpus ${PROJECT_SOURCE_DIR}/examples/scenes)
qmc_fuzz_harness(obj scene ${_c}/corpus_obj)
qmc_fuzz_harness(ply scene ${_c}/corpus_ply)
qmc_fuzz_harness(hdr image ${_c}/corpus_hdr)
qmc_fuzz_harness(pfm image ${_c}/corpus_pfm)
qmc_fuzz_harness(photonmap photonmap ${_c}/corpus_photonmap)
if("photonmap" IN_LIST QMCGI_BUILT_MODULES)
  add_executable(photonmap_corpus photonmap_corpus.c)
  target_link_libraries(photonmap_corpus PRIVATE qmcgi_static)
endif()
