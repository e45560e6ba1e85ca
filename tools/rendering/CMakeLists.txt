vc3d_add_tool(vc3d-render SOURCES vc3d_render.cpp LIBS vc3d::rendering)
