cmake_minimum_required(VERSION 3.25)
project(ellipsoids VERSION 0.1.0 LANGUAGES CXX)

# Release by default: this is a performance project.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(ELL_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ELL_BUILD_BENCH "Build the Google Benchmark programs" ON)

find_package(glm REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(OpenImageIO REQUIRED)
# Debian's OpenImageIO config lists /usr/include/opencv4 among its include directories even
# when OpenCV is not installed; drop include paths that do not exist rather than pulling in
# OpenCV's headers for nothing.
foreach(target OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util)
  if(TARGET ${target})
    get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    if(dirs)
      set(kept "")
      foreach(dir IN LISTS dirs)
        if(EXISTS "${dir}" OR dir MATCHES "^\\$<")
          list(APPEND kept "${dir}")
        endif()
      endforeach()
      set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${kept}")
    endif()
  endif()
endforeach()
find_package(hwy REQUIRED)
find_package(CLI11 REQUIRED)

add_compile_options(-Wall -Wextra)

# Sanitizer builds of the whole project and its tests: address (ASan + UBSan, UB fails the
# test) or thread (TSan). Example: cmake -S . -B build-asan -DELLIPSOIDS_SANITIZER=address
set(ELLIPSOIDS_SANITIZER "" CACHE STRING "address (ASan+UBSan) or thread (TSan); empty: none")
if(ELLIPSOIDS_SANITIZER STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(ELLIPSOIDS_SANITIZER STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(NOT ELLIPSOIDS_SANITIZER STREQUAL "")
  message(FATAL_ERROR "ELLIPSOIDS_SANITIZER must be address, thread or empty")
endif()

# The libFuzzer scene-loader target (clang): everything gets coverage and ASan + UBSan.
option(ELLIPSOIDS_FUZZ "Build tests/fuzz/scene_fuzzer (needs clang; see tools/fuzz.sh)" OFF)
if(ELLIPSOIDS_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Kernels: pure functions on plain arrays; no I/O, threads or allocation.
add_library(ell_kernels STATIC kernels/trace_tile.cpp)
target_include_directories(ell_kernels PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ell_kernels PUBLIC glm::glm hwy::hwy)
# Kernels and their tests must compile the same Highway targets (STYLE.md).
target_compile_definitions(ell_kernels PUBLIC HWY_COMPILE_ALL_ATTAINABLE)

# Everything but main: scene -> plan -> render -> image.
add_library(ell_core STATIC
  src/scene/scene_json.cpp
  src/scene/random_scene.cpp
  src/scene/fast_reader.cpp
  src/plan/frame_plan.cpp
  src/plan/screen_bounds.cpp
  src/render/progress.cpp
  src/render/render_frame.cpp
  src/render/stream_frame.cpp
  src/profile/tile_profile.cpp
  src/image/image_sink.cpp)
target_link_libraries(ell_core PUBLIC ell_kernels nlohmann_json::nlohmann_json TBB::tbb
                      OpenImageIO::OpenImageIO)

add_executable(ellipsoids src/cli/main.cpp)
target_link_libraries(ellipsoids PRIVATE ell_core CLI11::CLI11)
target_compile_definitions(ellipsoids PRIVATE ELL_VERSION="${PROJECT_VERSION}")

if(ELLIPSOIDS_FUZZ)
  add_executable(scene_fuzzer tests/fuzz/scene_fuzzer.cpp)
  target_link_libraries(scene_fuzzer PRIVATE ell_core)
  target_link_options(scene_fuzzer PRIVATE -fsanitize=fuzzer)
endif()

if(ELL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(tools)  # error_vs_time shares the tests' oracle
endif()
if(ELL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
