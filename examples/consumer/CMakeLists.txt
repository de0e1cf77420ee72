# A program using the installed package:
#   cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=/where/it/was/installed
# or the project's sources taken in directly (its tests and benchmarks left out):
#   cmake -S examples/consumer -B build-consumer -DELLIPSOIDS_SOURCE_DIR=/path/to/ellipsoids
cmake_minimum_required(VERSION 3.25)
project(ellipsoids_consumer LANGUAGES CXX)
if(ELLIPSOIDS_SOURCE_DIR)
  add_subdirectory(${ELLIPSOIDS_SOURCE_DIR} ellipsoids EXCLUDE_FROM_ALL)
else()
  find_package(ellipsoids 0.1 CONFIG REQUIRED)
endif()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE ellipsoids::ellipsoids)
# The package's program, as a target: run it from the build.
add_custom_target(program_version COMMAND ellipsoids::program --version)
