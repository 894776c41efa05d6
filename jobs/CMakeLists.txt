# jobs: experiment specs -> trial tasks on worker threads, aggregates, storage. No HTTP.
add_library(jobs STATIC
  src/cmaes_json.cpp
  src/evolution.cpp
  src/evolution_json.cpp
  src/json_reader.cpp
  src/parallel.cpp
  src/problems.cpp
  src/simulate.cpp
  src/spec.cpp
  src/stats.cpp
  src/world_json.cpp
)
target_include_directories(jobs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jobs
  PUBLIC simcore nlohmann_json::nlohmann_json
  PRIVATE Threads::Threads herdlab_warnings)
