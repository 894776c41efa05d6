# server: the `herdlab` executable. Thin: parse the command line or an HTTP request, call
# jobs, serialise the answer. No SQL and no simcore includes here.
find_package(Boost 1.74 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)  # gzip of the dashboard's files (src/static_files.cpp)
add_library(herdlab_server STATIC
  src/api.cpp                 # the route table and the one dispatch
  src/downloads.cpp           # CSV downloads, streamed
  src/events.cpp              # Server-Sent Events
  src/http_codec.cpp          # HTTP/1.x framing, bytes in and out (no sockets)
  src/http_server.cpp         # sockets on Asio, limits, stop
  src/task_threads.cpp        # the threads that answer requests
  src/metrics.cpp             # request counts and latency for /metrics
  src/responses.cpp           # JSON answers and the error format
  src/routes_controllers.cpp
  src/routes_experiments.cpp
  src/routes_service.cpp      # /health, /metrics, /openapi.json, /presets
  src/routes_trials.cpp       # POST /trials, on the worker pool
  src/routes_workbench.cpp    # a trial's replay, an experiment's trials, /compare
  src/security.cpp            # Host, Origin, Content-Type, token
  src/static_files.cpp        # the dashboard's files, allowlisted
  src/target.cpp              # request targets: decoding, route patterns
)
target_include_directories(herdlab_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(herdlab_server PUBLIC jobs Boost::headers Threads::Threads PRIVATE ZLIB::ZLIB herdlab_warnings)

# the OpenAPI document of schema/ (served at /openapi.json) and the presets (/presets)
herdlab_embed(herdlab_server embeddedOpenApi herdlab::server ${PROJECT_SOURCE_DIR}/schema ${PROJECT_SOURCE_DIR}/schema/openapi.json)
file(GLOB herdlab_presets CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/presets/*.json ${PROJECT_SOURCE_DIR}/presets/quick/*.json)
herdlab_embed(herdlab_server embeddedPresets herdlab::server ${PROJECT_SOURCE_DIR}/presets ${herdlab_presets})
# docs/specs.md: each field's help in GET /kinds
herdlab_embed(herdlab_server embeddedSpecsDoc herdlab::server ${PROJECT_SOURCE_DIR}/docs ${PROJECT_SOURCE_DIR}/docs/specs.md)

add_executable(herdlab
  src/main.cpp
  src/cli_backup.cpp
  src/cli_common.cpp
  src/cli_evolve.cpp
  src/cli_calibrate.cpp
  src/cli_import.cpp
  src/cli_run.cpp
  src/cli_serve.cpp
  src/cli_simulate.cpp
  src/install_layout.cpp      # data files relative to the executable
  src/progress.cpp
)
# run from the build tree (and only from there), the executable serves the source tree's web/;
# installed, it serves PREFIX/share/herdlab/web (install_layout.h)
# (the installed dashboard relative to the installed executable, as GNUInstallDirs lays them out)
file(RELATIVE_PATH herdlab_bin_to_web ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/herdlab/web)
set_source_files_properties(src/install_layout.cpp PROPERTIES COMPILE_DEFINITIONS
  "HERDLAB_BUILD_TREE_BIN_DIR=\"${CMAKE_BINARY_DIR}\";HERDLAB_SOURCE_WEB_DIR=\"${PROJECT_SOURCE_DIR}/web\";HERDLAB_INSTALLED_WEB_DIR=\"${herdlab_bin_to_web}\"")
target_link_libraries(herdlab PRIVATE herdlab_server jobs CLI11::CLI11 Threads::Threads herdlab_warnings)
set_target_properties(herdlab PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
if(HERDLAB_HAVE_MPI)
  target_link_libraries(herdlab PRIVATE herdlab_mpi)
  target_compile_definitions(herdlab PRIVATE HERDLAB_HAVE_MPI=1)
endif()
