find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(ell_tests
  scene_json_test.cpp
  frame_plan_test.cpp
  scalar_test.cpp
  render_test.cpp
  image_sink_test.cpp
  cli_test.cpp
  trace_tile_test.cpp
  screen_bounds_test.cpp
  tile_profile_test.cpp
  stream_frame_test.cpp
  fast_reader_test.cpp
  accuracy_test.cpp)
target_link_libraries(ell_tests PRIVATE ell_core hwy::hwy_test GTest::gtest_main)
target_compile_definitions(ell_tests PRIVATE
  ELL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  ELL_BINARY="$<TARGET_FILE:ellipsoids>")
add_dependencies(ell_tests ellipsoids)
gtest_discover_tests(ell_tests DISCOVERY_TIMEOUT 60)
