# Report programs (run by the scripts beside them, not by ctest).
add_executable(error_vs_time error_vs_time.cpp)
target_link_libraries(error_vs_time PRIVATE ell_core)

# The randomized stress run over the accepted range (src/verify/stress_scene.h): for N
# seconds, every path against the oracle; prints the failing seeds and their scenes.
add_executable(stress stress.cpp)
target_link_libraries(stress PRIVATE ell_core CLI11::CLI11)
