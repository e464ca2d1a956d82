# app/: the `mocap` executable, a thin argument parser over the modules.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(OSMESA_VERSION_PROBE QUIET osmesa)
endif()
set(mocap_ceres_version "${Ceres_VERSION}")
if(NOT mocap_ceres_version)
  set(mocap_ceres_version "not found")
endif()
set(mocap_mesa_version "${OSMESA_VERSION_PROBE_VERSION}")
if(NOT mocap_mesa_version)
  set(mocap_mesa_version "not found")
endif()
file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(mocap ${app_sources})
target_compile_definitions(mocap PRIVATE MOCAP_VERSION="${PROJECT_VERSION}"
  MOCAP_OPENCV_VERSION="${OpenCV_VERSION}" MOCAP_CERES_VERSION="${mocap_ceres_version}"
  MOCAP_MESA_VERSION="${mocap_mesa_version}")
target_link_libraries(mocap PRIVATE mocap_data mocap_capture mocap_solve mocap_retarget mocap_playback
  mocap_warnings CLI11::CLI11 nlohmann_json::nlohmann_json ${OpenCV_LIBS})
# `mocap bench` (app/bench.cpp): bench/CMakeLists.txt links the benchmark cases into this target and
# defines MOCAP_HAVE_BENCH when Google Benchmark is found.
