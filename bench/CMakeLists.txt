find_package(benchmark REQUIRED)
add_executable(bench_trial bench_trial.cpp)
target_link_libraries(bench_trial PRIVATE jobs benchmark::benchmark herdlab_warnings)
add_executable(bench_evolution bench_evolution.cpp)
target_link_libraries(bench_evolution PRIVATE jobs benchmark::benchmark herdlab_warnings)
add_executable(bench_stats bench_stats.cpp)
target_link_libraries(bench_stats PRIVATE jobs benchmark::benchmark herdlab_warnings)
add_executable(cost_table cost_table.cpp)
target_link_libraries(cost_table PRIVATE jobs herdlab_warnings)

# herdlab_enki (bench/enki/): the model of docs/model.md on Enki, the published study's
# simulator, as an independent cross-check of simcore/ (bench/enki_compare.sh). Built only
# where Enki's headers and library are found (Debian: libenki-dev); it uses nothing of
# herdlab's code and nothing links it. -DHERDLAB_ENKI=OFF leaves it out; ENKI_ROOT points
# the search at another installation.
option(HERDLAB_ENKI "Build bench/enki/herdlab_enki where Enki (libenki-dev) is installed" ON)
if(HERDLAB_ENKI)
  find_path(ENKI_INCLUDE_DIR enki/PhysicalEngine.h HINTS ${ENKI_ROOT} PATH_SUFFIXES include)
  find_library(ENKI_LIBRARY enki HINTS ${ENKI_ROOT} PATH_SUFFIXES lib)
  find_package(CLI11 QUIET)
  if(ENKI_INCLUDE_DIR AND ENKI_LIBRARY AND CLI11_FOUND)
    message(STATUS "Enki found (${ENKI_LIBRARY}): building bench/enki/herdlab_enki")
    add_executable(herdlab_enki enki/herdlab_enki.cpp)
    # SYSTEM: Enki's headers are not held to herdlab's warnings
    target_include_directories(herdlab_enki SYSTEM PRIVATE ${ENKI_INCLUDE_DIR})
    target_link_libraries(herdlab_enki PRIVATE ${ENKI_LIBRARY} CLI11::CLI11 herdlab_warnings)
  else()
    message(STATUS "Enki not found (libenki-dev; headers: ${ENKI_INCLUDE_DIR}, library: ${ENKI_LIBRARY}, "
                   "CLI11: ${CLI11_FOUND}): bench/enki/herdlab_enki is not built")
  endif()
else()
  message(STATUS "HERDLAB_ENKI is OFF: bench/enki/herdlab_enki is not built")
endif()
