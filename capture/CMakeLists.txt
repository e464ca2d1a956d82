# capture/: video and image input, AprilTag calibration, blob detection,
# matching, triangulation, tracking, labelling, gap filling.
# Depends on data/ only (never on playback/ or solve/).
file(GLOB capture_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(capture_sources)
  add_library(mocap_capture ${capture_sources})
  target_link_libraries(mocap_capture PUBLIC mocap_data
    PRIVATE mocap_warnings ${OpenCV_LIBS} Ceres::ceres apriltag::apriltag apriltag::apriltag-utils
    nlohmann_json::nlohmann_json)
else()
  add_library(mocap_capture INTERFACE)
  target_link_libraries(mocap_capture INTERFACE mocap_data)
endif()
