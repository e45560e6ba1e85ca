find_package(nlohmann_json 3.2 REQUIRED)
vc3d_add_test_suite(vc3d_nerf_tests
  SOURCES main.cpp grid_encoding_test.cpp harmonic_embedding_test.cpp occupancy_grid_test.cpp
          sampling_test.cpp blender_dataset_test.cpp training_test.cpp capture_dataset_test.cpp
          density_mesh_test.cpp capture_tool_test.cpp memory_estimate_test.cpp llff_test.cpp
          appearance_test.cpp camera_paths_test.cpp grid_mlp_test.cpp
  LIBS vc3d::rendering vc3d_nerf_recipe nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX
  SUITES grid_encoding harmonic_embedding occupancy_grid sampling blender_dataset training
         capture_dataset density_mesh capture_tool memory_estimate llff_capture appearance camera_paths
         grid_mlp)
# scripts/blender_to_capture.py (standard library only) runs on any Python 3.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
target_compile_definitions(vc3d_nerf_tests PRIVATE VC3D_PYTHON="${Python3_EXECUTABLE}")
if(TARGET vc3d-nerf)
  add_dependencies(vc3d_nerf_tests vc3d-nerf)
endif()
vc3d_precompile_torch(vc3d_nerf_tests torch/nn/module.h)
