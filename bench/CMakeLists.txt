find_package(benchmark REQUIRED)
add_executable(bench_trial bench_trial.cpp)
target_link_libraries(bench_trial PRIVATE jobs benchmark::benchmark herdlab_warnings)
