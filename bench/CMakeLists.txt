# Benchmarks (Google Benchmark): each figure beside a baseline measured in the
# same run (a plain read(), OpenCV's own routine, a memory pass). Not run by
# ctest: timings do not belong in tests on a shared machine.
# The cases are one OBJECT library linked into two programs, so Google
# Benchmark's static registration survives in both:
#   build/bin/mocap_bench [--benchmark_filter=C3d]   every case, Google Benchmark's own output
#   build/bin/mocap bench [--json]                   the table of bench_table.h (app/bench.cpp)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
# The labeller's case labels a real take prepared by the tests' export simulator.
add_library(mocap_bench_cases OBJECT ${bench_sources} ${CMAKE_CURRENT_SOURCE_DIR}/bench_table.cpp
  ${PROJECT_SOURCE_DIR}/tests/support/unlabelled_export.cpp)
# Real files: the in-repo copies (tests/data/real) and the shared set (where the GPL ones stay).
target_compile_definitions(mocap_bench_cases PRIVATE MOCAP_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data/real"
  MOCAP_REPO_REAL_DATA="${PROJECT_SOURCE_DIR}/tests/data/real")
target_link_libraries(mocap_bench_cases
  PUBLIC mocap_data mocap_capture mocap_solve mocap_retarget mocap_playback ${OpenCV_LIBS} Ceres::ceres
    benchmark::benchmark
  PRIVATE mocap_warnings)

add_executable(mocap_bench ${CMAKE_CURRENT_SOURCE_DIR}/bench_main.cpp $<TARGET_OBJECTS:mocap_bench_cases>)
target_link_libraries(mocap_bench PRIVATE mocap_data mocap_capture mocap_solve mocap_retarget mocap_playback
  ${OpenCV_LIBS} Ceres::ceres benchmark::benchmark mocap_warnings)

# `mocap bench`: the cases linked into the CLI (a directly linked OBJECT library
# brings its objects), and the switch that turns app/bench.cpp on.
if(TARGET mocap)
  target_link_libraries(mocap PRIVATE mocap_bench_cases)
  target_compile_definitions(mocap PRIVATE MOCAP_HAVE_BENCH=1)
endif()
