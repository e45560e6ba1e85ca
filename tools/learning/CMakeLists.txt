vc3d_add_tool(vc3d-cubes SOURCES cubes_main.cpp LIBS vc3d::learning)
vc3d_add_tool(vc3d-points SOURCES points_main.cpp LIBS vc3d::learning)
