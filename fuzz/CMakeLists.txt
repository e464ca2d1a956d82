# libFuzzer targets, one per reader (configure with clang and -DMOCAP_FUZZ=ON;
# scripts/fuzz does it). Each links the module whose reader it drives; the
# whole tree is built with -fsanitize=fuzzer-no-link,address,undefined.
# Adding a reader: a <name>_fuzz.cpp here, seeds for it in scripts/fuzz.
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cpp)
foreach(source ${fuzz_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE mocap_data mocap_capture)
endforeach()
