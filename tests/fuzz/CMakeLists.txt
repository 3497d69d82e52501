# libFuzzer targets (issue 12), label "fuzz": the config loader, the JSON
# command codec behind the line splitter, the binary frame decoder and the CSV
# reader. Only in a tree configured with IMUFUSE_FUZZ=ON and clang, where the
# whole build carries -fsanitize=fuzzer-no-link,address,undefined
# (tests/fuzz/run-fuzzers.sh makes that tree). Each ctest runs its target
# for IMUFUSE_FUZZ_SECONDS from the committed seeds in corpus/<name>/ and fails
# on any crash, leak, timeout or sanitizer report; what it found is kept in
# <build>/tests/fuzz/artifacts/ for the corpus once it is fixed.
set(IMUFUSE_FUZZ_SECONDS 60 CACHE STRING "How long ctest runs each fuzz target")
set(_targets config command frame csv)
foreach(name IN LISTS _targets)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  imufuse_warnings(fuzz_${name})
  add_test(NAME fuzz.${name}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run-one.sh $<TARGET_FILE:fuzz_${name}>
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${CMAKE_CURRENT_BINARY_DIR}/artifacts/${name}
                   ${IMUFUSE_FUZZ_SECONDS})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 600)
endforeach()
target_link_libraries(fuzz_config PRIVATE imufuse_config)
target_link_libraries(fuzz_command PRIVATE imufuse_codec)
target_link_libraries(fuzz_frame PRIVATE imufuse_codec)
target_link_libraries(fuzz_csv PRIVATE imufuse_codec)
