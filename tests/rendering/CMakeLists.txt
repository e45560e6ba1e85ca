vc3d_add_test_suite(vc3d_rendering_tests
  SOURCES main.cpp compositing_test.cpp camera_test.cpp sampler_test.cpp volume_renderer_test.cpp
          sdf_scene_test.cpp image_io_test.cpp image_metrics_test.cpp point_splat_test.cpp fit_views_test.cpp
          vc3d_render_tool_test.cpp
  LIBS vc3d::rendering
  SUITES compositing camera sampler volume_renderer sdf_scene image_io image_metrics point_splat fit_views
         vc3d_render_tool)
# The tool tests run the built executable.
if(TARGET vc3d-render)
  add_dependencies(vc3d_rendering_tests vc3d-render)
endif()
vc3d_precompile_torch(vc3d_rendering_tests torch/nn/module.h)
