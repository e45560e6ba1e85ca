add_executable(vc3d-bench-render render_bench.cpp)
target_link_libraries(vc3d-bench-render PRIVATE vc3d::rendering vc3d_tool_support)
vc3d_set_warnings(vc3d-bench-render)
