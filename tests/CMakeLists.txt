# One test executable per module folder (tests/<module>/*_test.cpp), each test
# registered in ctest as <module>/<Suite>.<Name>. Shared helpers: tests/support/.
include(GoogleTest)

add_library(mocap_test_support STATIC support/test_paths.cpp support/cli_runner.cpp support/unlabelled_export.cpp
  support/foot_plants.cpp)
target_include_directories(mocap_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(mocap_test_support PRIVATE
  MOCAP_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data/real"
  MOCAP_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}"
  MOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MOCAP_BIN="$<TARGET_FILE:mocap>")
target_link_libraries(mocap_test_support PUBLIC mocap_data GTest::gtest Eigen3::Eigen Ceres::ceres
  nlohmann_json::nlohmann_json)

foreach(module data capture solve retarget playback app)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cpp)
  if(sources)
    add_executable(${module}_tests ${sources})
    target_link_libraries(${module}_tests PRIVATE mocap_test_support mocap_warnings GTest::gtest_main)
    if(TARGET mocap_${module})
      target_link_libraries(${module}_tests PRIVATE mocap_${module})
    endif()
    if(module STREQUAL "app")
      add_dependencies(${module}_tests mocap)
    endif()
    gtest_discover_tests(${module}_tests TEST_PREFIX "${module}/" DISCOVERY_TIMEOUT 60
      WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  endif()
endforeach()
# The AprilTag detector and OpenCV check the studio's rendered boards and videos (studio_board_test.cpp).
if(TARGET playback_tests)
  target_link_libraries(playback_tests PRIVATE apriltag::apriltag apriltag::apriltag-utils ${OpenCV_LIBS})
endif()
# The interruption tests count the frames of the videos a stopped command left (interrupt_test.cpp).
# The character tests retarget in-process too, to compare with what the CLI wrote (retarget_cli_test.cpp).
if(TARGET app_tests)
  target_link_libraries(app_tests PRIVATE mocap_retarget ${OpenCV_LIBS})
endif()
# capture tests write videos and PNGs with OpenCV, render studio calibration footage (calibration_test.cpp) and
# fill round-trip gaps from the solved skeleton (roundtrip_test.cpp: solve/model_fill.h).
if(TARGET capture_tests)
  target_link_libraries(capture_tests PRIVATE mocap_playback mocap_solve ${OpenCV_LIBS})
  add_dependencies(capture_tests mocap)  # the triangulate command tests run the binary
endif()
