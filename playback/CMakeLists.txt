# playback/: the offscreen OpenGL renderer (OSMesa backend) and, later, the torus scene.
# Depends on data/ only: never on capture/ or solve/. GL and OSMesa types stay in
# the .cpp files and the private gl_api.h; public headers expose none.
file(GLOB playback_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mocap_playback ${playback_sources})
target_link_libraries(mocap_playback
  PUBLIC mocap_data
  # GL entry points are loaded through OSMesaGetProcAddress, so libOSMesa is the
  # only GL library on the link line (glvnd's libGL/libOpenGL ahead of it would
  # turn every call into a silent no-op).
  PRIVATE mocap_warnings PkgConfig::OSMESA)
# studio_board.cpp: tag bit patterns from apriltag, video and PNG output through OpenCV.
target_link_libraries(mocap_playback PRIVATE apriltag::apriltag ${OpenCV_LIBS})
# spacetime_jump.cpp: the jump's push-off and landing by space-time optimisation.
target_link_libraries(mocap_playback PRIVATE Ceres::ceres)
# window.cpp: SDL2 presents offscreen frames in a desktop window (no GL of its own).
if(TARGET SDL2::SDL2)
  target_link_libraries(mocap_playback PRIVATE SDL2::SDL2)
  set_source_files_properties(window.cpp PROPERTIES COMPILE_DEFINITIONS MOCAP_HAVE_WINDOW)
endif()
