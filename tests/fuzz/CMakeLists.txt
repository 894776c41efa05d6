# libFuzzer targets (clang only): configure a build of their own, e.g.
#   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DHERDLAB_FUZZ=ON && cmake --build build-fuzz --target fuzz -j2
# `fuzz` runs each target for HERDLAB_FUZZ_SECONDS (60) from the corpus in tests/fuzz/corpus.
set(HERDLAB_FUZZ_SECONDS 60 CACHE STRING "Seconds per fuzz target in the fuzz run")
set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
foreach(t fuzz_spec fuzz_router fuzz_http)
  add_executable(${t} ${t}.cpp)
  target_compile_options(${t} PRIVATE ${fuzz_flags} -g)
  target_link_options(${t} PRIVATE ${fuzz_flags})
endforeach()
target_link_libraries(fuzz_spec PRIVATE jobs)
target_link_libraries(fuzz_router PRIVATE herdlab_server)
target_link_libraries(fuzz_http PRIVATE herdlab_server)
add_custom_target(fuzz
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/fuzz-corpus/spec ${CMAKE_BINARY_DIR}/fuzz-corpus/router
          ${CMAKE_BINARY_DIR}/fuzz-corpus/http
  COMMAND $<TARGET_FILE:fuzz_spec> -max_total_time=${HERDLAB_FUZZ_SECONDS} -print_final_stats=1 -max_len=4096
          ${CMAKE_BINARY_DIR}/fuzz-corpus/spec ${CMAKE_CURRENT_SOURCE_DIR}/corpus/spec
  COMMAND $<TARGET_FILE:fuzz_router> -max_total_time=${HERDLAB_FUZZ_SECONDS} -print_final_stats=1 -max_len=4096
          ${CMAKE_BINARY_DIR}/fuzz-corpus/router ${CMAKE_CURRENT_SOURCE_DIR}/corpus/router
  COMMAND $<TARGET_FILE:fuzz_http> -max_total_time=${HERDLAB_FUZZ_SECONDS} -print_final_stats=1 -max_len=8192
          ${CMAKE_BINARY_DIR}/fuzz-corpus/http ${CMAKE_CURRENT_SOURCE_DIR}/corpus/http
  DEPENDS fuzz_spec fuzz_router fuzz_http
  USES_TERMINAL
  COMMENT "Fuzzing the spec parser, the request router and the HTTP layer")
