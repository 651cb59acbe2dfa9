# The Python module `otdf` (pybind11): build/python/otdf/ holds the package (src/otdf/__init__.py,
# the POT- and Gymnasium-shaped wrappers) and its extension _core: PYTHONPATH=build/python.
# Debian's pybind11-dev builds for Debian's /usr/bin/python3 (numpy, POT, pytest live there), not for
# another python3 that may come first on PATH.
if(NOT DEFINED PYTHON_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python of the otdf module")
endif()
if(OTDF_REQUIRE_COMPONENTS AND NOT OTDF_SANITIZE)
  find_package(pybind11 2.6 CONFIG REQUIRED)
else()
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
# Off by default in the sanitizer build: an ASan extension cannot be loaded into a plain python3.
if(pybind11_FOUND AND NOT OTDF_SANITIZE)
  set(_otdf_python_default ON)
else()
  set(_otdf_python_default OFF)
endif()
option(OTDF_BUILD_PYTHON "Build the Python module otdf (needs pybind11)" ${_otdf_python_default})
if(NOT OTDF_BUILD_PYTHON)
  return()
endif()
if(NOT pybind11_FOUND)
  message(FATAL_ERROR "OTDF_BUILD_PYTHON=ON needs pybind11 (Debian: pybind11-dev python3-dev)")
endif()
if(NOT TARGET otdf_mujoco)
  message(STATUS "otdf: the Python module needs MuJoCo; not built")
  return()
endif()

set(OTDF_PYTHON_DIR ${CMAKE_BINARY_DIR}/python)  # PYTHONPATH of the module
pybind11_add_module(otdf_python MODULE NO_EXTRAS
  ${CMAKE_CURRENT_SOURCE_DIR}/module.cpp ${CMAKE_CURRENT_SOURCE_DIR}/py_ot.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/py_env.cpp ${CMAKE_CURRENT_SOURCE_DIR}/py_train.cpp)
# One translation unit (unity build): the four files share pybind11's and Eigen's templates.
set_target_properties(otdf_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${OTDF_PYTHON_DIR}/otdf
                      UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
target_link_libraries(otdf_python PRIVATE otdf_trainer otdf_build_flags)
target_include_directories(otdf_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../otdf)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/otdf/__init__.py ${OTDF_PYTHON_DIR}/otdf/__init__.py COPYONLY)
