find_package(GTest REQUIRED)
find_package(box2d REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)  # server_tests gunzips the dashboard's files
include(GoogleTest)

# Sanitizer builds (HERDLAB_SANITIZE) take their TSAN_OPTIONS, ASAN_OPTIONS and
# UBSAN_OPTIONS from their test presets (CMakePresets.json; the test and every `herdlab` it
# starts inherit them): gtest_discover_tests passes a test's ENVIRONMENT on to ctest cut to
# its first entry, so each test here is given one variable at most.

# Every test but the cost model's own (cost_model_tests), and every `herdlab` the tests
# start, takes this machine for the reference machine instead of calibrating it
# (jobs/estimate/calibration.h, CalibrationMode): they need estimates, not this machine's
# speed. (A pool calibrates once per process, and ctest runs each test in a process of its
# own: half a core-second for each of the thirty pool tests.)
set(herdlab_reference_env "HERDLAB_CALIBRATION=reference")
# herdlab_test(NAME SOURCES ... LIBS ... [ENV VAR=VALUE...])
function(herdlab_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;ENV" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main herdlab_warnings)
  list(LENGTH T_ENV n)
  if(n GREATER 1)
    message(FATAL_ERROR "herdlab_test(${name}): one ENV variable at most (gtest_discover_tests keeps the first)")
  endif()
  # TIMEOUT: a test that hangs fails, with its output, rather than holding the suite up
  set(properties TIMEOUT 300)
  if(T_ENV)
    list(APPEND properties ENVIRONMENT "${T_ENV}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${properties})
endfunction()

herdlab_test(simcore_tests
  SOURCES simcore/sensors_test.cpp simcore/world_test.cpp simcore/metrics_test.cpp
          simcore/rng_test.cpp simcore/config_test.cpp simcore/trial_test.cpp
          simcore/box2d_timer_test.cpp simcore/cmaes_test.cpp simcore/engagement_test.cpp
  LIBS simcore box2d::box2d)

if(HERDLAB_SANITIZE)
  # a sanitizer build runs only the storage, pool, cost model and server tests (.ci/sanitize.sh)
  herdlab_test(jobs_tests SOURCES jobs/storage_test.cpp jobs/pool_test.cpp jobs/service_test.cpp LIBS jobs ENV ${herdlab_reference_env})
else()
  herdlab_test(jobs_tests
    SOURCES jobs/stats_test.cpp jobs/compare_stats_test.cpp jobs/simulate_test.cpp jobs/world_json_test.cpp jobs/evolution_test.cpp
            jobs/spec_test.cpp jobs/storage_test.cpp jobs/pool_test.cpp jobs/csv_test.cpp
            jobs/specs_doc_test.cpp jobs/service_test.cpp
    LIBS jobs
    ENV ${herdlab_reference_env})
endif()
# the cost model's tests measure this machine as HERDLAB_CALIBRATION says (unset: fully;
# the sanitizer builds: quickly)
herdlab_test(cost_model_tests SOURCES jobs/cost_model_test.cpp LIBS jobs)
target_compile_definitions(jobs_tests PRIVATE HERDLAB_PRESETS_DIR="${PROJECT_SOURCE_DIR}/presets" HERDLAB_DOCS_DIR="${PROJECT_SOURCE_DIR}/docs")

herdlab_test(cli_tests
  SOURCES cli/simulate_cli_test.cpp cli/evolve_cli_test.cpp cli/run_cli_test.cpp cli/stored_world_test.cpp
          cli/run_process.cpp
  LIBS nlohmann_json::nlohmann_json SQLite::SQLite3
  ENV ${herdlab_reference_env})
target_compile_definitions(cli_tests PRIVATE HERDLAB_BIN="$<TARGET_FILE:herdlab>"
                                             HERDLAB_FIXTURES="${PROJECT_SOURCE_DIR}/tests/fixtures")
add_dependencies(cli_tests herdlab)
if(HERDLAB_HAVE_MPI)
  # the RunCliMpi tests: mpirun -np 2 against one process
  target_compile_definitions(cli_tests PRIVATE HERDLAB_MPIRUN="${MPIEXEC_EXECUTABLE}")
else()
  message(WARNING "no MPI library: the MPI tests are left out (bash .ci/setup.sh installs Open MPI)")
endif()

herdlab_test(server_tests
  SOURCES server/server_test.cpp server/security_test.cpp server/http_test.cpp server/trials_test.cpp
          server/recovery_test.cpp server/durability_test.cpp server/serve_test.cpp server/workbench_test.cpp server/test_server.cpp cli/run_process.cpp
  LIBS nlohmann_json::nlohmann_json Boost::headers Threads::Threads SQLite::SQLite3 ZLIB::ZLIB
  ENV ${herdlab_reference_env})
target_compile_definitions(server_tests PRIVATE HERDLAB_BIN="$<TARGET_FILE:herdlab>")
add_dependencies(server_tests herdlab)
# a database that turns read-only under a running server (LD_PRELOAD; see the file)
add_library(herdlab_test_readonly_vfs MODULE server/readonly_vfs.cpp)
target_link_libraries(herdlab_test_readonly_vfs PRIVATE SQLite::SQLite3)
target_compile_definitions(server_tests PRIVATE HERDLAB_TEST_READONLY_VFS="$<TARGET_FILE:herdlab_test_readonly_vfs>")
add_dependencies(server_tests herdlab_test_readonly_vfs)

herdlab_test(api_tests
  SOURCES server/openapi_test.cpp server/api_test.cpp
  LIBS herdlab_server
  ENV ${herdlab_reference_env})
target_compile_definitions(api_tests PRIVATE HERDLAB_OPENAPI="${PROJECT_SOURCE_DIR}/schema/openapi.json")

# the dashboard in Debian's chromium through playwright-core (web/node_modules, from npm ci)
find_program(NODE node)
if(NODE AND EXISTS /usr/bin/chromium AND EXISTS ${PROJECT_SOURCE_DIR}/web/node_modules/playwright-core)
  # One test per file (each starts its own server and browser). How they share two cores
  # with the C++ tests (ctest -j2): a browser file keeps about 1.5 cores busy, and a C++
  # test, which mostly waits on the servers and processes it starts, about 0.7. So the
  # longest browser files run one at a time (a lock of their own), started first and
  # longest first, while the other slot runs the C++ tests; the rest start, longest first,
  # once every C++ test has (a negative COST: ctest starts higher costs first, and keeps a
  # test's own COST rather than the timings of its last runs). Two browser files at once
  # from the start had left the C++ tests to the end, on a core and a half.
  set(herdlab_web_beside workbench_run workbench_list workbench_compare workbench_query)
  set(herdlab_web_after dashboard workbench_live accessibility)
  file(GLOB herdlab_web_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/web/*.test.mjs)
  foreach(file ${herdlab_web_tests})
    get_filename_component(name ${file} NAME_WE)
    add_test(NAME web_${name} COMMAND ${NODE} --test ${file})
    set_tests_properties(web_${name} PROPERTIES
      ENVIRONMENT "HERDLAB_BIN=$<TARGET_FILE:herdlab>;HERDLAB_WEB=${PROJECT_SOURCE_DIR}/web;${herdlab_reference_env}"
      TIMEOUT 600
      # `ctest -LE browser`: the C++ tests alone (about half a minute), the loop between changes
      LABELS browser)
    list(FIND herdlab_web_beside ${name} beside)
    list(FIND herdlab_web_after ${name} after)
    if(beside GREATER -1)
      math(EXPR cost "1000 - ${beside}")
      set_tests_properties(web_${name} PROPERTIES COST ${cost} RESOURCE_LOCK herdlab_browser_beside)
    elseif(after GREATER -1)
      math(EXPR cost "-1 - ${after}")
      set_tests_properties(web_${name} PROPERTIES COST ${cost})
    else()
      set_tests_properties(web_${name} PROPERTIES COST -100)
    endif()
  endforeach()
else()
  message(WARNING "the browser tests need node, /usr/bin/chromium and web/node_modules: run bash .ci/setup.sh test")
endif()

# cmake --install into a temporary prefix, moved; the installed herdlab serves its own
# dashboard and the presets from any folder (tests/install/install_test.sh)
find_program(CURL curl)
if(CURL)
  add_test(NAME install_and_serve COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(install_and_serve PROPERTIES TIMEOUT 120 ENVIRONMENT "${herdlab_reference_env}")
else()
  message(WARNING "the install test needs curl: run bash .ci/setup.sh test")
endif()
