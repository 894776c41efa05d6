# jobs: experiment specs -> trial tasks on worker threads, aggregates, storage. No HTTP.
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)
find_package(SQLite3 REQUIRED)
# MPI (herdlab run under mpirun): HERDLAB_HAVE_MPI tells server/ and tests/ too
set(HERDLAB_HAVE_MPI OFF)
set(MPI_CXX_SKIP_MPICXX ON)  # the C API only, not the deprecated C++ bindings
if(HERDLAB_MPI STREQUAL "ON")
  find_package(MPI REQUIRED COMPONENTS CXX)
  set(HERDLAB_HAVE_MPI ON)
elseif(HERDLAB_MPI STREQUAL "AUTO" AND NOT HERDLAB_FUZZ)
  find_package(MPI QUIET COMPONENTS CXX)
  set(HERDLAB_HAVE_MPI ${MPI_CXX_FOUND})
endif()
set(HERDLAB_HAVE_MPI ${HERDLAB_HAVE_MPI} PARENT_SCOPE)
message(STATUS "herdlab: MPI mode ${HERDLAB_HAVE_MPI}")

add_library(jobs STATIC
  src/estimate/calibration.cpp
  src/estimate/correction.cpp
  src/estimate/cost_model.cpp
  src/estimate/estimate.cpp
  src/estimate/reference.cpp
  src/evolution/cmaes_json.cpp
  src/evolution/evolution.cpp
  src/evolution/evolution_json.cpp
  src/provenance.cpp
  src/results/archive.cpp
  src/results/compare.cpp
  src/results/csv.cpp
  src/results/eta.cpp
  src/results/results.cpp
  src/results/stored.cpp
  src/running/evolution_job.cpp
  src/running/job.cpp
  src/running/parallel.cpp
  src/running/pool.cpp
  src/running/simulate.cpp
  src/running/sweep_job.cpp
  src/service/experiments.cpp
  src/spec/controllers.cpp
  src/spec/evolution_params.cpp
  src/spec/json_reader.cpp
  src/spec/kinds.cpp
  src/spec/param_reader.cpp
  src/spec/problems.cpp
  src/spec/scenario.cpp
  src/spec/spec.cpp
  src/spec/specs_doc.cpp
  src/spec/world_json.cpp
  src/stats/compare_stats.cpp
  src/stats/stats.cpp
  src/storage/identity.cpp
  src/storage/migrations.cpp
  src/storage/sqlite.cpp
  src/storage/storage.cpp
)
target_include_directories(jobs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jobs
  PUBLIC simcore nlohmann_json::nlohmann_json
  PRIVATE Threads::Threads SQLite::SQLite3 herdlab_warnings)

# provenance (jobs/provenance.h): the version, the compiler, and the git commit, looked up
# at every build (the header changes only when the commit does)
set(herdlab_git_header ${CMAKE_CURRENT_BINARY_DIR}/generated/herdlab_git_commit.h)
add_custom_target(herdlab_git_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DOUTPUT=${herdlab_git_header} -P ${PROJECT_SOURCE_DIR}/cmake/git_commit.cmake
  BYPRODUCTS ${herdlab_git_header}
  COMMENT "Looking up the git commit"
  VERBATIM)
add_dependencies(jobs herdlab_git_commit)
target_include_directories(jobs PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
set_source_files_properties(src/provenance.cpp PROPERTIES COMPILE_DEFINITIONS
  "HERDLAB_VERSION=\"${PROJECT_VERSION}\";HERDLAB_COMPILER=\"${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}\"")

# the SQL migrations of schema/, embedded so the binary needs no files at run time
file(GLOB herdlab_migrations CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/schema/[0-9][0-9][0-9]_*.sql)
herdlab_embed(jobs embeddedMigrations herdlab::jobs ${PROJECT_SOURCE_DIR}/schema ${herdlab_migrations})

# herdlab run under MPI (jobs/running/mpi.h): only the herdlab executable links it
if(HERDLAB_HAVE_MPI)
  add_library(herdlab_mpi STATIC src/running/mpi.cpp)
  target_link_libraries(herdlab_mpi PUBLIC jobs MPI::MPI_CXX PRIVATE Threads::Threads herdlab_warnings)
endif()
