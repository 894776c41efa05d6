# server: the `herdlab` executable. Thin: parse the command line (or, later, HTTP
# requests), call one jobs function, print the answer. No simcore includes here.
add_executable(herdlab
  src/main.cpp
  src/cli_common.cpp
  src/cli_evolve.cpp
  src/cli_run.cpp
  src/cli_simulate.cpp
  src/progress.cpp
)
target_link_libraries(herdlab PRIVATE jobs CLI11::CLI11 Threads::Threads herdlab_warnings)
set_target_properties(herdlab PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
