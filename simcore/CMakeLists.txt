# simcore: the science. Box2D world, sensors, controllers, element dynamics, metrics,
# CMA-ES. No JSON, SQLite, HTTP or threads here. Configures alone too:
#   cmake -S simcore -B build-simcore && cmake --build build-simcore
cmake_minimum_required(VERSION 3.20)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(herdlab_simcore LANGUAGES CXX)
  include(${CMAKE_CURRENT_SOURCE_DIR}/../cmake/cxx_defaults.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/../cmake/warnings.cmake)
endif()

find_package(box2d REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_library(simcore STATIC
  src/box2d_timer.cpp
  src/box2d_version.cpp
  src/cmaes.cpp
  src/config.cpp
  src/controller.cpp
  src/metrics.cpp
  src/sensors.cpp
  src/world.cpp
  src/trial.cpp
)
target_include_directories(simcore PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(simcore PUBLIC Eigen3::Eigen PRIVATE box2d::box2d herdlab_warnings)
