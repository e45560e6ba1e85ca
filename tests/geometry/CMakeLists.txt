find_package(nlohmann_json 3 REQUIRED)
vc3d_add_test_suite(vc3d_geometry_tests
  SOURCES main.cpp ply_io_test.cpp point_io_test.cpp point_io_foreign_test.cpp offset_constraints_test.cpp mls_implicit_test.cpp
    marching_cubes_test.cpp mesh_quality_test.cpp reconstruct_test.cpp noise_test.cpp
    scan_scale_test.cpp tools_test.cpp reconstruct_memory_test.cpp surface_experiment_tool_test.cpp
  LIBS vc3d::geometry nlohmann_json::nlohmann_json
  SUITES ply_io point_io point_io_foreign offset_constraints mls_implicit marching_cubes_suite mesh_quality_suite
    reconstruct_suite scan_scale reconstruct_tool reconstruct_memory surface_experiment_tool noise_estimation)
if(TARGET vc3d-reconstruct)
  add_dependencies(vc3d_geometry_tests vc3d-reconstruct)
endif()
if(TARGET vc3d-surface-experiment)
  add_dependencies(vc3d_geometry_tests vc3d-surface-experiment)
endif()
if(VC3D_WITH_MPI AND TARGET vc3d-reconstruct)
  find_package(MPI REQUIRED COMPONENTS CXX)
  add_test(NAME vc3d_reconstruct_mpi
    COMMAND ${CMAKE_COMMAND} -D TOOL=$<TARGET_FILE:vc3d-reconstruct> -D MPIEXEC=${MPIEXEC_EXECUTABLE}
      -D WORK=${CMAKE_CURRENT_BINARY_DIR}/mpi_reconstruct -P ${CMAKE_CURRENT_SOURCE_DIR}/mpi_reconstruct.cmake)
  set_tests_properties(vc3d_reconstruct_mpi PROPERTIES TIMEOUT 600)
endif()
