# The Python module `ellipsoids` (pybind11 and numpy from Debian): the library's interface
# with numpy arrays, built into build/python/ and installed to ELLIPSOIDS_PYTHON_DIR.
# Debian's python3 first, whose numpy and pytest tools/install_deps.sh installs (a pyenv or
# venv python3 earlier on PATH has neither).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG)
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(WARNING "pybind11 or Python's headers not found (tools/install_deps.sh installs "
                  "pybind11-dev and python3-dev): the Python module is not built")
  return()
endif()
pybind11_add_module(ellipsoids_python src/python/module.cpp)
target_link_libraries(ellipsoids_python PRIVATE ell_api)
set_target_properties(ellipsoids_python PROPERTIES
  OUTPUT_NAME ellipsoids LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
# Debian's python3 reads PREFIX/lib/python3/dist-packages for /usr and
# PREFIX/lib/python3.X/dist-packages for /usr/local.
set(ELLIPSOIDS_PYTHON_DIR
    "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where `cmake --install` puts the Python module, under the prefix")
install(TARGETS ellipsoids_python LIBRARY DESTINATION ${ELLIPSOIDS_PYTHON_DIR})
set(ELL_PYTHON_MODULE_DIR ${PROJECT_BINARY_DIR}/python)
