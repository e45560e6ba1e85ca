# The pytest suite of the Python module (python/), run by Debian's python3-pytest with the
# module's interpreter and the build tree's package on PYTHONPATH. Skipped when the module is
# not built (VC3D_PYTHON off or its dependencies missing: python/CMakeLists.txt says which).
if(NOT TARGET vc3d_python)
  return()
endif()
set(vc3d_pytest_env
  PYTHONPATH=${VC3D_PYTHON_BUILD_DIR}
  VC3D_VERSION=${PROJECT_VERSION}
  VC3D_DATA_DIR=${VC3D_DATA_DIR}
  VC3D_EXAMPLES_DIR=${PROJECT_SOURCE_DIR}/examples/python
  PYTHONDONTWRITEBYTECODE=1  # no __pycache__ in the source tree
  # Two threads, and OpenMP threads that sleep rather than spin between parallel regions: under
  # ctest -j 2 next to compiles, spinning made the thousands of tiny calls of gradcheck 70x slower.
  OMP_NUM_THREADS=2
  OMP_WAIT_POLICY=passive)
if(TARGET vc3d-reconstruct)
  # The reconstruction binding is compared with the tool's mesh.ply on the shipped bunny.
  list(APPEND vc3d_pytest_env VC3D_RECONSTRUCT_TOOL=$<TARGET_FILE:vc3d-reconstruct>)
endif()
# -p no:cacheprovider: no .pytest_cache in the source tree; exit code 5 (nothing collected)
# fails the test like any other non-zero code.
add_test(NAME vc3d_python
  COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(vc3d_python PROPERTIES ENVIRONMENT "${vc3d_pytest_env}" TIMEOUT 300)
