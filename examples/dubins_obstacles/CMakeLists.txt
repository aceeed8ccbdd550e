# An out-of-tree project on an installed statlin: a problem of its own
# (dubins_obstacles.hpp, dubins_obstacles.toml) registered with a program that
# solves it, checks the plan by re-integration and Monte Carlo and continues it
# in the noise level. It uses only the installed package:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<statlin prefix>
#   cmake --build build && build/dubins_obstacles out
cmake_minimum_required(VERSION 3.20)
project(dubins_obstacles LANGUAGES CXX)

find_package(statlin 0.1 REQUIRED)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# The problem's defaults, embedded as a string: the TOML stays a file next to
# the model, as a built-in problem's does.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/dubins_obstacles.toml DUBINS_OBSTACLES_TOML)
configure_file(dubins_obstacles_config.hpp.in
  ${CMAKE_CURRENT_BINARY_DIR}/generated/dubins_obstacles_config.hpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/dubins_obstacles.toml)

add_executable(dubins_obstacles main.cpp)
target_include_directories(dubins_obstacles PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
  ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(dubins_obstacles PRIVATE statlin::statlin)
