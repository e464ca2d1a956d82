# Benchmarks (Google Benchmark): each figure beside a baseline measured in the same run.
add_executable(mocap_bench bench_main.cpp)
target_link_libraries(mocap_bench PRIVATE mocap_data mocap_warnings benchmark::benchmark)
