# retarget/: motion transfer between rigs with IK foot constraints (issue: retarget).
# Depends on data/ only (two-bone IK and ground surfaces live in data/).
add_library(mocap_retarget INTERFACE)
target_link_libraries(mocap_retarget INTERFACE mocap_data)
