# Tool scaffolding shared by every executable (CLI11, yaml-cpp, thread setup, progress).
find_package(yaml-cpp REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
add_library(vc3d_tool_support STATIC
  common/config.cpp
  common/progress.cpp
  common/tool_main.cpp)
target_include_directories(vc3d_tool_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(vc3d_tool_support PUBLIC vc3d::common CLI11::CLI11 yaml-cpp
  PRIVATE torch OpenMP::OpenMP_CXX)
target_compile_definitions(vc3d_tool_support PRIVATE VC3D_DATA_DIR="${VC3D_DATA_DIR}"
  VC3D_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
vc3d_set_warnings(vc3d_tool_support)

# `cmake --build <build> --target vc3d-tools` builds the libraries and every tool, without the
# tests and benchmarks (what `make demo` needs).
add_custom_target(vc3d-tools)

# vc3d_add_tool(<name> SOURCES ... LIBS ...): an executable in <build>/bin, installed, part of
# vc3d-tools.
function(vc3d_add_tool name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE vc3d_tool_support ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE VC3D_DATA_DIR="${VC3D_DATA_DIR}")
  vc3d_set_warnings(${name})
  add_dependencies(vc3d-tools ${name})
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()

# The training tools' data-parallel options and local launcher (common/data_parallel_tool.h).
add_library(vc3d_data_parallel_tool STATIC common/data_parallel_tool.cpp)
target_link_libraries(vc3d_data_parallel_tool PUBLIC vc3d_tool_support vc3d::learning)
vc3d_set_warnings(vc3d_data_parallel_tool)

# One folder of tools per subsystem.
foreach(subsystem rendering nerf learning geometry report)
  add_subdirectory(${subsystem})
endforeach()
