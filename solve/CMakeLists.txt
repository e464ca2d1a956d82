# solve/: Ceres fit of the skeleton to labelled markers (issue: solve).
# Depends on data/ only; Ceres Jets stay inside this module.
add_library(mocap_solve INTERFACE)
target_link_libraries(mocap_solve INTERFACE mocap_data)
