# The installed package: libellipsoids.so (the public interface of include/ellipsoids/ and
# everything under it), the program, the headers, CMake's package files and a pkg-config
# file. A consumer needs only these: the renderer's own dependencies are the shared
# library's private ones.
include(CMakePackageConfigHelpers)

add_library(ellipsoids_lib SHARED src/api/ellipsoids.cpp)
add_library(ellipsoids::ellipsoids ALIAS ellipsoids_lib)
target_link_libraries(ellipsoids_lib PRIVATE ell_core)
target_include_directories(ellipsoids_lib PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(ellipsoids_lib PUBLIC cxx_std_17)
# Only the interface's symbols (ELLIPSOIDS_API) are exported, none of the static libraries'
# under it.
target_link_options(ellipsoids_lib PRIVATE -Wl,--exclude-libs,ALL)
set_target_properties(ellipsoids_lib PROPERTIES
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  OUTPUT_NAME ellipsoids EXPORT_NAME ellipsoids
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
set_target_properties(ellipsoids PROPERTIES EXPORT_NAME program)
add_executable(ellipsoids::program ALIAS ellipsoids)  # as the installed package names it

install(TARGETS ellipsoids_lib ellipsoids EXPORT ellipsoidsTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES include/ellipsoids/ellipsoids.h ${PROJECT_BINARY_DIR}/include/ellipsoids/version.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/ellipsoids)
set(ELL_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/ellipsoids)
install(EXPORT ellipsoidsTargets NAMESPACE ellipsoids:: DESTINATION ${ELL_CMAKE_DIR})
configure_package_config_file(cmake/ellipsoidsConfig.cmake.in
  ${PROJECT_BINARY_DIR}/ellipsoidsConfig.cmake INSTALL_DESTINATION ${ELL_CMAKE_DIR})
# Before 1.0 a minor release may change the interface (docs/library.md).
write_basic_package_version_file(${PROJECT_BINARY_DIR}/ellipsoidsConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/ellipsoidsConfig.cmake
  ${PROJECT_BINARY_DIR}/ellipsoidsConfigVersion.cmake DESTINATION ${ELL_CMAKE_DIR})
# pkg-config's file finds the prefix from its own place, so the prefix may move.
file(RELATIVE_PATH ELL_PC_TO_PREFIX /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)
configure_file(cmake/ellipsoids.pc.in ${PROJECT_BINARY_DIR}/ellipsoids.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/ellipsoids.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
