# Report programs (run by the scripts beside them, not by ctest).
add_executable(error_vs_time error_vs_time.cpp)
target_link_libraries(error_vs_time PRIVATE ell_core)
