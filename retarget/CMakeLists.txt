# retarget/: motion transfer between rigs with IK foot constraints (issue: retarget).
# Depends on data/ only (two-bone IK and ground surfaces live in data/, shared with playback/).
file(GLOB retarget_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(retarget_sources)
  add_library(mocap_retarget ${retarget_sources})
  target_link_libraries(mocap_retarget PUBLIC mocap_data PRIVATE mocap_warnings)
else()
  add_library(mocap_retarget INTERFACE)
  target_link_libraries(mocap_retarget INTERFACE mocap_data)
endif()
