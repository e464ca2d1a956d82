# data/: plain value types, forward kinematics, and every file format.
# The bottom of the dependency graph: depends on third-party libraries only.
# Third-party types (tinygltf, OpenCV, toml++, pugixml) stay in the .cpp files.
add_library(mocap_data
  animation.cpp
  board.cpp
  bvh.cpp
  c3d.cpp
  camera_files.cpp
  camera_rig.cpp
  formats.cpp
  gltf.cpp
  io.cpp
  joint_map.cpp
  kinematics.cpp
  marker_set.cpp
  marker_trajectories.cpp
  model_files.cpp
  motion.cpp
  rotation.cpp
  skeleton.cpp
  skinned_mesh.cpp
  trc.cpp
)
target_include_directories(mocap_data PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(mocap_data PRIVATE MOCAP_ASSET_DIR="${CMAKE_CURRENT_SOURCE_DIR}/assets")
target_link_libraries(mocap_data
  PUBLIC Eigen3::Eigen
  PRIVATE mocap_warnings ${OpenCV_LIBS} TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json
          tomlplusplus::tomlplusplus pugixml::pugixml)
