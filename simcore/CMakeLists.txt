# simcore: the science. Box2D world, sensors, controllers, element dynamics, metrics,
# CMA-ES. No JSON, SQLite, HTTP or threads here.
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
