# The Python module `vc3d` (docs/python.md): pybind11 bindings of the learning and rendering ops
# (torch tensors in and out through libtorch_python, autograd through vc3d's own C++ backward
# kernels) and of the geometry pipeline (NumPy arrays in and out).
#
# Built when VC3D_PYTHON is on (the default) and all of these are found, otherwise skipped with
# a STATUS line saying what is missing:
#   - a Python 3 interpreter with its headers: Python3_EXECUTABLE, by default Debian's
#     /usr/bin/python3 when it exists (the python3 first on PATH may be another interpreter
#     without torch: ../shared/docs/toolchain.md);
#   - pybind11 (Debian's pybind11-dev, CMake config);
#   - torch for that interpreter (python3-torch, built on the same libtorch1.13 as libtorch-dev)
#     and its libtorch_python.
#
# Layout, in the build tree and under the install prefix alike:
#   <build>/python/vc3d/__init__.py, <build>/python/vc3d/_core.<abi>.so   (PYTHONPATH=<build>/python)
#   <prefix>/${VC3D_PYTHON_INSTALL_DIR}/vc3d/...                       (cmake --install)

if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the vc3d module")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(NOT Python3_FOUND)
  message(STATUS "vc3d: Python module off: no Python 3 interpreter with headers (python3-dev)")
  return()
endif()
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "vc3d: Python module off: pybind11 not found (pybind11-dev)")
  return()
endif()
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import torch; print(torch.__version__)"
                OUTPUT_VARIABLE VC3D_PYTHON_TORCH_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE torch_rc ERROR_QUIET)
find_library(VC3D_TORCH_PYTHON_LIBRARY torch_python HINTS ${TORCH_INSTALL_PREFIX}/lib)
if(NOT torch_rc EQUAL 0 OR NOT VC3D_TORCH_PYTHON_LIBRARY)
  message(STATUS "vc3d: Python module off: ${Python3_EXECUTABLE} cannot import torch or "
                 "libtorch_python is missing (python3-torch)")
  return()
endif()
message(STATUS "vc3d: Python module for ${Python3_EXECUTABLE} (${Python3_VERSION}), torch "
               "${VC3D_PYTHON_TORCH_VERSION}, pybind11 ${pybind11_VERSION}")

set(VC3D_PYTHON_INSTALL_DIR
    ${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages
    CACHE STRING "Install folder (relative to the prefix) of the Python package vc3d")
set(VC3D_PYTHON_BUILD_DIR ${CMAKE_CURRENT_BINARY_DIR} CACHE INTERNAL
    "PYTHONPATH of the vc3d package in the build tree")

# pybind11 adds link-time optimisation unless CMAKE_INTERPROCEDURAL_OPTIMIZATION is defined; LTO of a
# libtorch translation unit costs minutes on this class of machine for no measurable gain.
set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)
pybind11_add_module(vc3d_python MODULE src/module.cpp src/ops.cpp src/geometry.cpp)
target_link_libraries(vc3d_python PRIVATE vc3d::learning vc3d::rendering vc3d::geometry
  ${VC3D_TORCH_PYTHON_LIBRARY})
# vc3d.__version__ comes from project(VERSION) like <vc3d/version.h>.
target_compile_definitions(vc3d_python PRIVATE VC3D_PYTHON_VERSION="${PROJECT_VERSION}")
vc3d_set_warnings(vc3d_python)
set_target_properties(vc3d_python PROPERTIES
  OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/vc3d)

# The pure-Python part of the package, copied beside the extension whenever it changes.
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/vc3d/__init__.py
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/vc3d/__init__.py
          ${CMAKE_CURRENT_BINARY_DIR}/vc3d/__init__.py
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vc3d/__init__.py
  VERBATIM)
add_custom_target(vc3d_python_package ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/vc3d/__init__.py)
add_dependencies(vc3d_python vc3d_python_package)

# Installed next to the libraries: RPATH from <prefix>/<python dir>/vc3d to <prefix>/<libdir>.
file(RELATIVE_PATH vc3d_python_rpath /${VC3D_PYTHON_INSTALL_DIR}/vc3d /${CMAKE_INSTALL_LIBDIR})
set_target_properties(vc3d_python PROPERTIES INSTALL_RPATH "$ORIGIN/${vc3d_python_rpath}")
install(TARGETS vc3d_python LIBRARY DESTINATION ${VC3D_PYTHON_INSTALL_DIR}/vc3d)
install(FILES vc3d/__init__.py DESTINATION ${VC3D_PYTHON_INSTALL_DIR}/vc3d)
