# data/: plain value types, forward kinematics, and every file format.
# The bottom of the dependency graph: depends on third-party libraries only.
# Third-party types (tinygltf, OpenCV, toml++, pugixml) stay in the .cpp files.
file(GLOB data_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mocap_data ${data_sources})
target_include_directories(mocap_data PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(mocap_data PRIVATE MOCAP_ASSET_DIR="${CMAKE_CURRENT_SOURCE_DIR}/assets")
target_link_libraries(mocap_data
  PUBLIC Eigen3::Eigen
  PRIVATE mocap_warnings ${OpenCV_LIBS} TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json
          tomlplusplus::tomlplusplus pugixml::pugixml)
