cmake_minimum_required(VERSION 3.25)
project(mocap VERSION 0.1.0 LANGUAGES CXX)

# The folder tree is the dependency graph: data/ at the bottom, the four stage
# modules side by side on it, app/ (the `mocap` executable) composing them.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(MOCAP_WERROR "Treat warnings as errors" OFF)
# Sanitizer builds (scripts/sanitize, scripts/fuzz): ASan + UBSan over every
# target; any UB report aborts the test that caused it.
option(MOCAP_SANITIZE "Build everything with -fsanitize=address,undefined" OFF)
# libFuzzer targets (fuzz/): needs clang; builds the reader modules only.
option(MOCAP_FUZZ "Build the libFuzzer targets in fuzz/ (clang)" OFF)
if(MOCAP_SANITIZE OR MOCAP_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Under ASan Eigen stops trusting malloc's alignment and switches to its
  # handmade aligned allocator (pointer + 16); Ceres, linked in prebuilt
  # without ASan, frees Eigen buffers with plain free(). Once the linker took
  # our out-of-line Eigen aligned_malloc for Ceres' calls, every sparse
  # Cholesky in Ceres freed a pointer it had not got from malloc. ASan's malloc
  # is 16-byte aligned here, as glibc's: tell Eigen so, as in Ceres' build.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
if(MOCAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MOCAP_FUZZ needs clang (configure with -DCMAKE_CXX_COMPILER=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
add_library(mocap_warnings INTERFACE)
target_compile_options(mocap_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
if(MOCAP_WERROR)
  target_compile_options(mocap_warnings INTERFACE -Werror)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d features2d)
find_package(TinyGLTF 2.7 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(pugixml REQUIRED)
find_package(Threads REQUIRED)
find_package(Ceres 2.1 REQUIRED)
# The AprilTag detector (capture/) and the tag bit patterns (playback/studio_board.cpp).
find_package(apriltag 3.3 REQUIRED)
# playback/: OSMesa has no CMake config, only a pkg-config file.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
# `mocap play --window`: SDL2 (libsdl2-dev) opens the window; without it the
# build still works and --window says it is not built.
find_package(SDL2 CONFIG QUIET)

add_subdirectory(data)
add_subdirectory(capture)
if(MOCAP_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()
add_subdirectory(solve)
add_subdirectory(retarget)
add_subdirectory(playback)
add_subdirectory(app)

include(CTest)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_subdirectory(bench)
endif()
