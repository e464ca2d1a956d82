# capture/: video and image input, AprilTag calibration, blob detection,
# matching, triangulation, tracking, labelling, gap filling (issue: capture).
# Depends on data/ only. Sources arrive with that stage; the target exists now
# so that the dependency graph is fixed from the start.
add_library(mocap_capture INTERFACE)
target_link_libraries(mocap_capture INTERFACE mocap_data)
