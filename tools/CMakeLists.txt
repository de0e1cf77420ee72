# Report programs (run by the scripts beside them, not by ctest).
add_executable(error_vs_time error_vs_time.cpp)
target_link_libraries(error_vs_time PRIVATE ell_core)

# The randomized stress run over the accepted range (src/verify/stress_scene.h): for N
# seconds, every path against the oracle; prints the failing seeds and their scenes.
add_executable(stress stress.cpp)
target_link_libraries(stress PRIVATE ell_core CLI11::CLI11)

# The benchmarks' workload scenes as files (src/scene/random_scene.h, WorkloadScene).
add_executable(workload_scene workload_scene.cpp)
target_link_libraries(workload_scene PRIVATE ell_core CLI11::CLI11)
# Its files load: one of each family, checked by `ellipsoids info`.
foreach(family uniform deep needles clustered)
  add_test(NAME workload_scene_${family}
           COMMAND sh -c "$<TARGET_FILE:workload_scene> ${family} 200 -o ${family}200.json && $<TARGET_FILE:ellipsoids> info ${family}200.json"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endforeach()
