# Benchmarks (Google Benchmark): each figure beside a baseline measured in the
# same run (a plain read(), OpenCV's own routine, a memory pass). Not run by
# ctest: timings do not belong in tests on a shared machine. Run:
#   build/bin/mocap_bench            (or --benchmark_filter=C3d)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
if(bench_sources)
  add_executable(mocap_bench ${bench_sources})
  target_compile_definitions(mocap_bench PRIVATE MOCAP_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data/real")
  target_link_libraries(mocap_bench PRIVATE mocap_data mocap_capture mocap_solve mocap_retarget mocap_playback mocap_warnings ${OpenCV_LIBS} benchmark::benchmark benchmark::benchmark_main)
endif()
