find_package(benchmark REQUIRED)

add_library(ell_bench_util STATIC fma_peak.cpp store_probe.cpp)
target_link_libraries(ell_bench_util PUBLIC ell_core benchmark::benchmark)
target_compile_definitions(ell_bench_util PUBLIC ELL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The probe's loops of vector stores are what they measure: clang would turn the loop of zero
# stores into a memset call (its loop idioms), and the memory-write floor's "plain" writer
# (BM_FrameOverFloor) into a second memset.
set_source_files_properties(store_probe.cpp PROPERTIES COMPILE_OPTIONS -fno-builtin-memset)

foreach(name kernels render image)
  add_executable(${name}_bench ${name}_bench.cpp)
  target_link_libraries(${name}_bench PRIVATE ell_bench_util)
endforeach()

add_executable(api_bench api_bench.cpp)
target_link_libraries(api_bench PRIVATE ell_api benchmark::benchmark)
target_compile_definitions(api_bench PRIVATE ELL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# CI smoke pass: every benchmark body runs once, on the small cases (no timing asserted).
if(ELL_BUILD_TESTS)
  add_test(NAME bench_smoke_kernels
           COMMAND kernels_bench --benchmark_min_time=0.01)
  add_test(NAME bench_smoke_render
           COMMAND render_bench --benchmark_min_time=0.01
                   "--benchmark_filter=/512/|BM_FrameOverFloor/canonical-unlit/16384/threads:2|BM_StoreOverlap/stream")
  add_test(NAME bench_smoke_api
           COMMAND api_bench --benchmark_min_time=0.01 --benchmark_filter=/512)
  add_test(NAME bench_smoke_image
           COMMAND image_bench --benchmark_min_time=0.01 --benchmark_filter=/1024)
  # tools/floor_ratio.py's run path on one case, into the build tree: it reads
  # BM_FrameOverFloor's JSON counters, so a renamed counter or case fails here.
  add_test(NAME floor_ratio_run
           COMMAND ${ELL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/floor_ratio.py
                   --build ${CMAKE_BINARY_DIR} --runs 1 --repetitions 1
                   --cases canonical-unlit/16384/threads:2
                   --csv ${CMAKE_CURRENT_BINARY_DIR}/frame_over_floor_run.csv
                   --png ${CMAKE_CURRENT_BINARY_DIR}/frame_over_floor_run.png)
  # tools/bench_table.py on a few quick cases, once each: every table it reads (kernel rate
  # against scalar-float, the FMA bound, frames against scalar-float) has its row, so a
  # renamed benchmark or counter, or a single repetition's report, fails here.
  add_test(NAME bench_table_run
           COMMAND ${ELL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/bench_table.py
                   --build ${CMAKE_BINARY_DIR} --repetitions 1
                   "--filter=BM_Intersect/(scalar-float|sse4)$|BM_FmaPeak/sse4$|BM_Frame/(scalar-float|sse4)/canonical/512/")
  set_tests_properties(bench_table_run PROPERTIES PASS_REGULAR_EXPRESSION
    "\\| sse4 \\| [0-9.]+ G \\| [0-9.]+x \\|.*\\| sse4 \\| [0-9.]+ \\| [0-9.]+ \\| [0-9.]+ \\| [0-9]+% \\|.*\\| canonical 512² \\| sse4 \\| [0-9.]+ \\| [0-9.]+ \\| [0-9.]+x \\| [0-9.]+x \\|")
endif()

# The Embree comparison, when Debian's libembree-dev is installed (apt-get install
# libembree-dev; not part of tools/install_deps.sh, so CI does not need it).
find_package(embree 3 QUIET)
if(embree_FOUND)
  add_executable(embree_bench embree_bench.cpp)
  target_link_libraries(embree_bench PRIVATE ell_bench_util embree)
  # The baseline's SIMD (Highway's static target) AVX-512 (skylake-avx512: the AVX3 target;
  # -march=native names AVX3_DL, which this Highway and compiler do not build).
  target_compile_options(embree_bench PRIVATE -march=skylake-avx512)
  message(STATUS "embree ${embree_VERSION}: building bench/embree_bench")
else()
  message(STATUS "embree 3 not found: bench/embree_bench not built (apt-get install libembree-dev)")
endif()
