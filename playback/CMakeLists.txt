# playback/: the OSMesa renderer and the torus scene (issues: studio, playback).
# Depends on data/ only: never on capture/ or solve/.
add_library(mocap_playback INTERFACE)
target_link_libraries(mocap_playback INTERFACE mocap_data)
