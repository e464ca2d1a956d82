# libFuzzer targets, one per reader (configure with clang and -DMOCAP_FUZZ=ON;
# scripts/fuzz does it). Each links the data module (and the one capture
# source, the 2D centroid reader, that a target drives), all built with
# -fsanitize=fuzzer-no-link,address,undefined; the rest of capture is not
# built, which keeps this build a few minutes on two cores.
# Adding a reader: a <name>_fuzz.cpp here, seeds for it in scripts/fuzz.
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cpp)
foreach(source ${fuzz_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE mocap_data)
endforeach()
target_sources(points2d_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/capture/points2d.cpp)
