cmake_minimum_required(VERSION 3.20)
project(herdlab VERSION 0.1.0 LANGUAGES CXX)

include(cmake/cxx_defaults.cmake)
include(GNUInstallDirs)  # bin/, share/, share/doc/herdlab/ under the prefix (CMAKE_INSTALL_*DIR)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(HERDLAB_BUILD_TESTS "Build the tests" ON)
# the benchmarks (bench/): on by default when Google Benchmark is installed
find_package(benchmark QUIET)
option(HERDLAB_BENCHMARKS "Build the benchmarks (needs Google Benchmark)" ${benchmark_FOUND})
option(HERDLAB_FUZZ "Build the libFuzzer targets (clang) and the fuzz target" OFF)
# thread: ThreadSanitizer; address: AddressSanitizer with UndefinedBehaviorSanitizer.
# .ci/run builds both and runs the storage, pool and server tests in them.
set(HERDLAB_SANITIZE "" CACHE STRING "Build with sanitizers: thread, or address (with undefined)")
set_property(CACHE HERDLAB_SANITIZE PROPERTY STRINGS "" thread address)
# MPI (`mpirun -np K herdlab run SPEC.json`): AUTO builds it in when an MPI library is found
set(HERDLAB_MPI AUTO CACHE STRING "Build herdlab run's MPI mode: AUTO, ON or OFF")
set_property(CACHE HERDLAB_MPI PROPERTY STRINGS AUTO ON OFF)

# warnings for our own targets only (cmake/warnings.cmake); each folder finds its own
# dependencies (simcore/ configures alone: cmake -S simcore -B build-simcore)
include(cmake/warnings.cmake)

if(HERDLAB_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -g -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(HERDLAB_SANITIZE STREQUAL "address")
  # every finding stops the process (a server under test exits, so its test fails)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -g -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(NOT HERDLAB_SANITIZE STREQUAL "")
  message(FATAL_ERROR "HERDLAB_SANITIZE must be thread, address or empty, not '${HERDLAB_SANITIZE}'")
endif()

if(HERDLAB_FUZZ)
  # coverage and sanitizers for every library the fuzz targets reach
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# herdlab_embed(target function namespace base files...): compiles the files into `target`
# as `namespace::function()` (schema/embed.cmake)
function(herdlab_embed target function namespace base)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${function}.cpp)
  list(SORT ARGN)
  string(REPLACE ";" "|" files "${ARGN}")
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DBASE=${base} "-DFILES=${files}" -DOUTPUT=${out} -DNAMESPACE=${namespace} -DFUNCTION=${function}
            -P ${PROJECT_SOURCE_DIR}/schema/embed.cmake
    DEPENDS ${ARGN} ${PROJECT_SOURCE_DIR}/schema/embed.cmake
    COMMENT "Embedding ${function}"
    VERBATIM)
  target_sources(${target} PRIVATE ${out})
endfunction()

add_subdirectory(simcore)
add_subdirectory(jobs)
add_subdirectory(server)

if(HERDLAB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HERDLAB_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(HERDLAB_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# cmake --install build --prefix P: P/bin/herdlab, its data files in P/share/herdlab (the
# executable finds the dashboard relative to itself: server/src/install_layout.h) and the
# model document in P/share/doc/herdlab
install(TARGETS herdlab RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES web/index.html DESTINATION ${CMAKE_INSTALL_DATADIR}/herdlab/web)
install(DIRECTORY web/css web/js DESTINATION ${CMAKE_INSTALL_DATADIR}/herdlab/web)
install(DIRECTORY web/vendor DESTINATION ${CMAKE_INSTALL_DATADIR}/herdlab/web OPTIONAL)  # from npm ci (.ci/setup.sh)
install(DIRECTORY presets/ DESTINATION ${CMAKE_INSTALL_DATADIR}/herdlab/presets FILES_MATCHING PATTERN "*.json")
install(PROGRAMS docs/herdlab.sbatch DESTINATION ${CMAKE_INSTALL_DATADIR}/herdlab)
# the README, and the docs it links, beside it as in the repository (docs/model.md also
# where earlier installs had it)
install(FILES README.md CHANGELOG.md CONTRIBUTING.md LICENSE docs/model.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs FILES_MATCHING PATTERN "*.md" PATTERN "*.png")
