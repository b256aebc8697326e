cmake_minimum_required(VERSION 3.20)
project(HyperServo VERSION 0.1.0 LANGUAGES CXX)
# The compile database drives the clang-tidy name check (tests/tools/name_length_check.py) and editors.
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(HYPERSERVO_BUILD_TESTS "Build the test suite" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core calib3d imgproc imgcodecs videoio video aruco)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
# Offscreen rendering (Mesa llvmpipe) and AprilTag detection.
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(APRILTAG REQUIRED IMPORTED_TARGET apriltag)
# LibTorch (Debian's libtorch-dev) is used only inside core's nn/ and train/ sources.
find_package(Torch REQUIRED)

# Where the built-in object models, cameras and protocol presets live: the
# source tree for a build-tree binary, the install prefix for an installed one.
set(HYPERSERVO_RESOURCE_DIR_BUILD "${CMAKE_CURRENT_SOURCE_DIR}/resources")
include(GNUInstallDirs)
set(HYPERSERVO_RESOURCE_DIR_INSTALL "${CMAKE_INSTALL_FULL_DATADIR}/hyperservo")

add_subdirectory(core)
find_package(Qt6 6.2 REQUIRED COMPONENTS Core Gui Widgets OpenGLWidgets Charts Concurrent)
add_subdirectory(widgets)
add_subdirectory(app)
add_subdirectory(bench)

install(DIRECTORY resources/ DESTINATION ${CMAKE_INSTALL_DATADIR}/hyperservo)

if(HYPERSERVO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(packaging/CPackConfig.cmake)
