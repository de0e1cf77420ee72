# A program using the installed package:
#   cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=/where/it/was/installed
cmake_minimum_required(VERSION 3.16)
project(ellipsoids_consumer LANGUAGES CXX)
find_package(ellipsoids 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE ellipsoids::ellipsoids)
# The program the package installs, as a target: run it from the build.
add_custom_target(program_version COMMAND ellipsoids::program --version)
