# jobs: experiment specs -> trial tasks on worker threads, aggregates, storage. No HTTP.
add_library(jobs STATIC
  src/archive.cpp
  src/cmaes_json.cpp
  src/evolution.cpp
  src/evolution_json.cpp
  src/identity.cpp
  src/json_reader.cpp
  src/parallel.cpp
  src/pool.cpp
  src/problems.cpp
  src/results.cpp
  src/simulate.cpp
  src/spec.cpp
  src/sqlite.cpp
  src/storage.cpp
  src/migrations.cpp
  src/stats.cpp
  src/compare_stats.cpp
  src/world_json.cpp
)
target_include_directories(jobs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jobs
  PUBLIC simcore nlohmann_json::nlohmann_json
  PRIVATE Threads::Threads SQLite::SQLite3 herdlab_warnings)

# the SQL migrations of schema/, embedded so the binary needs no files at run time
file(GLOB herdlab_migrations CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/schema/[0-9][0-9][0-9]_*.sql)
herdlab_embed(jobs embeddedMigrations herdlab::jobs ${PROJECT_SOURCE_DIR}/schema ${herdlab_migrations})

# herdlab run under MPI (jobs/mpi.h): only the herdlab executable links it
if(HERDLAB_HAVE_MPI)
  add_library(herdlab_mpi STATIC src/mpi.cpp)
  target_link_libraries(herdlab_mpi PUBLIC jobs MPI::MPI_CXX PRIVATE Threads::Threads herdlab_warnings)
endif()
