find_package(GTest REQUIRED)
include(GoogleTest)

set(ELL_TEST_SOURCES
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
  fill_policy_test.cpp
  fast_reader_test.cpp
  accuracy_test.cpp
  contract_test.cpp
  api_test.cpp)

# The suite (or the SOURCES given) against one build of the program (ell_add_program's
# SUFFIX); ctest names its tests PREFIX + the gtest name, and runs those FILTER selects.
function(ell_add_tests suffix prefix filter)
  cmake_parse_arguments(PARSE_ARGV 3 arg "" "" "SOURCES;PROPERTIES")
  if(NOT arg_SOURCES)
    set(arg_SOURCES ${ELL_TEST_SOURCES})
  endif()
  add_executable(ell_tests${suffix} ${arg_SOURCES})
  target_link_libraries(ell_tests${suffix} PRIVATE ell_api${suffix} hwy::hwy_test GTest::gtest_main)
  target_compile_definitions(ell_tests${suffix} PRIVATE
    ELL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    ELL_BINARY="$<TARGET_FILE:ellipsoids${suffix}>")
  add_dependencies(ell_tests${suffix} ellipsoids${suffix})
  if(arg_PROPERTIES)
    set(properties PROPERTIES ${arg_PROPERTIES})
  endif()
  gtest_discover_tests(ell_tests${suffix} TEST_PREFIX "${prefix}" TEST_FILTER "${filter}"
                       DISCOVERY_TIMEOUT 120 ${properties})
endfunction()

ell_add_tests("" "" "*")
if(ELLIPSOIDS_SANITIZER_TESTS)
  # Every test under ASan + UBSan (UB is fatal: -fno-sanitize-recover).
  ell_add_tests(_asan "asan." "*")
  # The threaded ones under TSan; the suppressions cover only frames inside Debian's
  # uninstrumented oneTBB and OpenImageIO.
  ell_add_tests(_tsan "tsan." "Render.*:TileProfile.*:StreamFrame*:TileBinning.*"
                SOURCES render_test.cpp screen_bounds_test.cpp stream_frame_test.cpp
                        tile_profile_test.cpp
                PROPERTIES ENVIRONMENT "TSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/tsan.supp")
endif()

# Debian's python3 first: tools/install_deps.sh installs its matplotlib, which a pyenv or
# venv python3 earlier on PATH does not have.
find_program(ELL_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(ELL_PYTHON3 python3 REQUIRED)

# The excerpts in docs/ and README.md match the code they quote (tools/doc_excerpts.py).
add_test(NAME docs_excerpts COMMAND ${ELL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/doc_excerpts.py --check)

# Every relative link and image of README.md and docs/ resolves inside the repository.
add_test(NAME docs_links COMMAND ${ELL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/check_links.py)
# Every #include of src/ and kernels/ goes down the layers (tools/check_layers.py's ALLOWED).
add_test(NAME include_layers COMMAND ${ELL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/check_layers.py)
# The README's set-up commands: the second is exactly what .ci/run runs.
add_test(NAME readme_commands
         COMMAND ${ELL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/check_readme_commands.py)

# tools/floor_ratio.py reads the committed BM_FrameOverFloor points, fits its model and
# plots them (into the build tree): the CSV and the script stay in step.
add_test(NAME floor_ratio_from_csv
         COMMAND ${ELL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/floor_ratio.py --from-csv
                 --csv ${PROJECT_SOURCE_DIR}/docs/benchmarks/frame_over_floor.csv
                 --png ${CMAKE_CURRENT_BINARY_DIR}/frame_over_floor.png)
# A selection (--since, --until) with no rows is refused.
add_test(NAME floor_ratio_since_empty
         COMMAND ${ELL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/floor_ratio.py --from-csv --since 9999
                 --csv ${PROJECT_SOURCE_DIR}/docs/benchmarks/frame_over_floor.csv
                 --png ${CMAKE_CURRENT_BINARY_DIR}/frame_over_floor_empty.png)
set_tests_properties(floor_ratio_since_empty PROPERTIES WILL_FAIL TRUE)

# The installed package: examples/consumer built against a fresh `cmake --install` with
# find_package and with pkg-config, run, its image the installed program's.
add_test(NAME install_consumer
         COMMAND ${CMAKE_COMMAND} -E env CXX=${CMAKE_CXX_COMPILER}
                 ${CMAKE_CURRENT_SOURCE_DIR}/consumer_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})

# The Python module, with pytest (cmake/python.cmake builds it when pybind11 is found).
if(TARGET ellipsoids_python)
  add_test(NAME python_module
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_module PROPERTIES ENVIRONMENT
    "PYTHONPATH=${ELL_PYTHON_MODULE_DIR};ELL_BINARY=$<TARGET_FILE:ellipsoids>;ELL_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()
