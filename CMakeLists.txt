cmake_minimum_required(VERSION 3.25)
# The compiler, unless one is chosen (-DCMAKE_CXX_COMPILER=..., or CXX=... at the first
# configure): Debian's clang-14 (tools/install_deps.sh installs it). GCC 12 spills far more
# of the covered rows' eight packets in step (AVX-512's 32 vector registers), and the kernel
# it builds is slower (PERF: BM_CanonicalTiles/avx3/lit). A build directory keeps the
# compiler it was made with.
if(NOT DEFINED CMAKE_CXX_COMPILER AND NOT DEFINED ENV{CXX})
  find_program(ELL_CLANGXX clang++-14)
  if(ELL_CLANGXX)
    set(CMAKE_CXX_COMPILER "${ELL_CLANGXX}")
  else()
    message(WARNING "clang++-14 not found (tools/install_deps.sh): the default compiler builds "
                    "slower kernels")
  endif()
endif()
project(ellipsoids VERSION 0.1.0 LANGUAGES CXX)

# Release by default: this is a performance project.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Tests, benchmarks and the sanitizer copies only when this is the project being built, not
# one another project takes in (add_subdirectory, FetchContent).
option(ELL_BUILD_TESTS "Build the GoogleTest suite" ${PROJECT_IS_TOP_LEVEL})
option(ELL_BUILD_BENCH "Build the Google Benchmark programs" ${PROJECT_IS_TOP_LEVEL})
option(ELLIPSOIDS_PYTHON "Build the Python module (needs pybind11-dev, python3-dev)" ON)
# The static libraries go into the shared library and the Python module too. The program is
# a position-independent executable already, so its code is the same.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
include(GNUInstallDirs)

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
find_package(ZLIB REQUIRED)
find_package(CLI11 REQUIRED)

add_compile_options(-Wall -Wextra)

# Sanitizer flags, one definition for both uses below: address = ASan + UBSan with UB fatal
# (-fno-sanitize-recover), thread = TSan.
set(ELL_ASAN_COMPILE -fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
set(ELL_ASAN_LINK -fsanitize=address,undefined)
# TSan's reports name inlined frames only with line tables: oneTBB's task objects are built
# in our functions from its headers, and tests/tsan.supp matches them by their tbb:: names.
set(ELL_TSAN_COMPILE -fsanitize=thread -fno-omit-frame-pointer -gline-tables-only)
set(ELL_TSAN_LINK -fsanitize=thread)

# A whole build under one sanitizer (for the fuzzer, or by hand):
#   cmake -S . -B build-asan -DELLIPSOIDS_SANITIZER=address
set(ELLIPSOIDS_SANITIZER "" CACHE STRING "address (ASan+UBSan) or thread (TSan); empty: none")
if(ELLIPSOIDS_SANITIZER STREQUAL "address")
  add_compile_options(${ELL_ASAN_COMPILE})
  add_link_options(${ELL_ASAN_LINK})
elseif(ELLIPSOIDS_SANITIZER STREQUAL "thread")
  add_compile_options(${ELL_TSAN_COMPILE})
  add_link_options(${ELL_TSAN_LINK})
elseif(NOT ELLIPSOIDS_SANITIZER STREQUAL "")
  message(FATAL_ERROR "ELLIPSOIDS_SANITIZER must be address, thread or empty")
endif()

# The test suite's sanitizer runs (tests/CMakeLists.txt): the same libraries and program
# built again as *_asan and *_tsan in this tree, so one ctest runs the whole suite under
# ASan + UBSan and the threaded tests under TSan beside the plain build.
option(ELLIPSOIDS_SANITIZER_TESTS "Also build and run the suite under ASan+UBSan and TSan"
       ${PROJECT_IS_TOP_LEVEL})
if(NOT ELLIPSOIDS_SANITIZER STREQUAL "")
  set(ELLIPSOIDS_SANITIZER_TESTS OFF)  # the whole build is already instrumented
endif()

# The libFuzzer scene-loader target (clang): everything gets coverage and ASan + UBSan. The
# kernels are compiled for AVX3 and the portable EMU128 only: the fuzzer runs the best
# supported target, and every other one instrumented so would multiply its build time.
option(ELLIPSOIDS_FUZZ "Build tests/fuzz/scene_fuzzer (needs clang; see tools/fuzz.sh)" OFF)
if(ELLIPSOIDS_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link ${ELL_ASAN_COMPILE})
  add_link_options(${ELL_ASAN_LINK})
  add_compile_definitions(
    "HWY_DISABLED_TARGETS=(HWY_AVX3_DL|HWY_AVX2|HWY_SSE4|HWY_SSSE3)")
endif()

# The program's libraries and executable, as target names with SUFFIX, compiled and linked
# with the given flags (empty: the plain build).
function(ell_add_program suffix compile_flags link_flags)
  # Kernels: pure functions on plain arrays; no I/O, threads or allocation.
  add_library(ell_kernels${suffix} STATIC kernels/trace_tile.cpp)
  target_include_directories(ell_kernels${suffix} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(ell_kernels${suffix} PUBLIC glm::glm hwy::hwy)
  # Kernels and their tests compile the same Highway targets: every target a test runs is
  # one the program ships.
  target_compile_definitions(ell_kernels${suffix} PUBLIC HWY_COMPILE_ALL_ATTAINABLE)
  target_compile_options(ell_kernels${suffix} PUBLIC ${compile_flags})
  # No memset calls made of the kernels' loops of vector stores (clang's loop idioms turn
  # ClearPixels' zero stores into one, and a call spills the packets' vectors around it).
  # The memsets the code writes stay calls. PERF: BM_Ours/random1000/unlit,
  # BM_CanonicalTiles/avx3/unlit
  target_compile_options(ell_kernels${suffix} PRIVATE -fno-builtin-memset)
  target_link_options(ell_kernels${suffix} PUBLIC ${link_flags})
  if(compile_flags)
    # The sanitizer variants leave out SSSE3, which differs from SSE4 in a few emulated ops
    # (same four lanes, same code): the plain build tests all five targets against the
    # scalar path, and one target less is a fifth less of the variants' slowest compiles.
    target_compile_definitions(ell_kernels${suffix} PUBLIC HWY_DISABLED_TARGETS=HWY_SSSE3)
  endif()
  if("-fsanitize=address,undefined" IN_LIST compile_flags OR ELLIPSOIDS_FUZZ OR
     ELLIPSOIDS_SANITIZER STREQUAL "address")
    # The kernels' translation unit is every Highway target's kernel instantiations, each a
    # few large functions of inlined vector code. Nearly all of its compile time under ASan
    # + UBSan goes to use-after-scope poisoning of the many scoped locals and to UBSan's
    # null, alignment, object-size and pointer-overflow checks on every pointer: these are
    # left out of this one file (heap and stack-buffer checks, and every other UBSan check,
    # stay). A null pointer still faults; Highway's loads and stores are intrinsics the
    # alignment check never sees; the locals whose address a kernel takes (PacketArray,
    # staging buffers) are never used out of their scope; ASan checks every access against
    # the real bounds of heap and stack objects at run time, which object-size does only for
    # the sizes the compiler can see; and the kernels' pointer arithmetic is offsets into
    # frame buffers whose accesses ASan checks.
    target_compile_options(ell_kernels${suffix} PRIVATE -fno-sanitize-address-use-after-scope
                           -fno-sanitize=null,alignment,object-size,pointer-overflow)
  endif()

  # Everything but main: scene -> plan -> render -> image.
  add_library(ell_core${suffix} STATIC
    src/scene/scene_json.cpp
    src/scene/random_scene.cpp
    src/scene/fast_reader.cpp
    src/scene/camera_path.cpp
    src/plan/frame_plan.cpp
    src/plan/precision.cpp
    src/plan/plan_vectors.cpp
    src/plan/screen_bounds.cpp
    src/plan/tile_sort.cpp
    src/render/fill_policy.cpp
    src/render/frame_setup.cpp
    src/render/frame_size.cpp
    src/render/progress.cpp
    src/render/render.cpp
    src/render/render_frame.cpp
    src/render/stream_frame.cpp
    src/profile/tile_profile.cpp
    src/verify/verify.cpp
    src/verify/stress_scene.cpp
    src/image/image_sink.cpp
    src/image/png_writer.cpp)
  target_link_libraries(ell_core${suffix} PUBLIC ell_kernels${suffix} nlohmann_json::nlohmann_json
                        TBB::tbb OpenImageIO::OpenImageIO ZLIB::ZLIB)
  target_include_directories(ell_core${suffix} PUBLIC ${PROJECT_SOURCE_DIR}/include
                             ${PROJECT_BINARY_DIR}/include)

  # The public interface (include/ellipsoids/ellipsoids.h) over the core.
  add_library(ell_api${suffix} STATIC src/api/ellipsoids.cpp)
  target_link_libraries(ell_api${suffix} PUBLIC ell_core${suffix})

  add_executable(ellipsoids${suffix} src/cli/main.cpp)
  target_link_libraries(ellipsoids${suffix} PRIVATE ell_api${suffix} CLI11::CLI11)
  target_compile_definitions(ellipsoids${suffix} PRIVATE ELL_VERSION="${PROJECT_VERSION}")
endfunction()

# The plan's records are formed in double, one SIMD target or another: no FMA contraction,
# so every target forms the same bits (src/plan/plan_vectors.h).
set_source_files_properties(src/plan/plan_vectors.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
configure_file(include/ellipsoids/version.h.in include/ellipsoids/version.h @ONLY)
ell_add_program("" "" "")
include(cmake/package.cmake)  # the shared library, install rules, CMake and pkg-config files
if(ELLIPSOIDS_PYTHON)
  include(cmake/python.cmake)
endif()
if(ELL_BUILD_TESTS AND ELLIPSOIDS_SANITIZER_TESTS)
  ell_add_program(_asan "${ELL_ASAN_COMPILE}" "${ELL_ASAN_LINK}")
  ell_add_program(_tsan "${ELL_TSAN_COMPILE}" "${ELL_TSAN_LINK}")
endif()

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
