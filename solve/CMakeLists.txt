# solve/: Ceres fit of the skeleton to labelled markers (subject calibration +
# motion). Depends on data/ only; Ceres Jets stay inside this module.
file(GLOB solve_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(solve_sources)
  add_library(mocap_solve ${solve_sources})
  target_link_libraries(mocap_solve PUBLIC mocap_data PRIVATE mocap_warnings Ceres::ceres)
else()
  add_library(mocap_solve INTERFACE)
  target_link_libraries(mocap_solve INTERFACE mocap_data)
endif()
