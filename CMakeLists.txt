cmake_minimum_required(VERSION 3.18)
# C is enabled because PCL's VTK config needs MPI::MPI_C (docs: ../shared/docs/toolchain.md).
project(vc3d VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_program(VC3D_CCACHE ccache)
if(VC3D_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER ${VC3D_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${VC3D_CCACHE})
endif()

option(VC3D_BUILD_TESTS "Build the Boost.Test suites" ON)
option(VC3D_BUILD_TOOLS "Build the command-line tools" ON)
option(VC3D_BUILD_BENCH "Build the benchmarks" ON)

# Every executable lands in <build>/bin, every library in <build>/lib.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

include(GNUInstallDirs)
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
set(VC3D_CMAKE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/vc3d)

# Public dependencies: Eigen (geometry), libtorch (rendering, learning), OpenMP.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Torch REQUIRED)
find_package(OpenMP REQUIRED)

# Per-target warnings; no -march=native so binaries run on any x86-64.
function(vc3d_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
endfunction()

# libtorch headers dominate compile time. Sources include the parts they use (<torch/types.h>
# for tensors: a file including only it compiles in about 10 s on this class of machine,
# against 17 s for the umbrella <torch/torch.h>, which no source includes), and targets with
# several libtorch sources precompile the parts all their sources share once (a source then
# starts in 2-4 s).
option(VC3D_PRECOMPILE_TORCH "Precompile the libtorch headers shared by a target's sources" ON)
# vc3d_precompile_torch(<target> [<header>...]): precompiles <torch/types.h> and the headers given.
function(vc3d_precompile_torch target)
  if(VC3D_PRECOMPILE_TORCH)
    list(TRANSFORM ARGN PREPEND "<")
    list(TRANSFORM ARGN APPEND ">")
    target_precompile_headers(${target} PRIVATE <torch/types.h> ${ARGN})
  endif()
endfunction()

# Shared data shipped with the project and the course datasets beside the checkout.
set(VC3D_DATA_DIR ${PROJECT_SOURCE_DIR}/data)
set(VC3D_SHARED_DATA_DIR ${PROJECT_SOURCE_DIR}/../shared/data CACHE PATH
    "Folder of the public datasets (bunny, lego_400, reference); optional")

# vc3d_add_library(<name> SOURCES ... [PUBLIC ...] [PRIVATE ...]): a shared library vc3d_<name>,
# exported as vc3d::<name>, headers under <name>/include installed as they are.
function(vc3d_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(vc3d_${name} SHARED ${ARG_SOURCES})
  add_library(vc3d::${name} ALIAS vc3d_${name})
  set_target_properties(vc3d_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME vc3d_${name})
  target_include_directories(vc3d_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(vc3d_${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
  vc3d_set_warnings(vc3d_${name})
  install(TARGETS vc3d_${name} EXPORT vc3dTargets
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

add_subdirectory(common)
add_subdirectory(rendering)
add_subdirectory(learning)
add_subdirectory(geometry)

if(VC3D_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(VC3D_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# The Python module vc3d (python/, docs/python.md): built when Python 3 (/usr/bin/python3 by
# default), pybind11 and that interpreter's torch are found; python/ says what is missing if not.
option(VC3D_PYTHON "Build the Python module vc3d when Python 3, pybind11 and torch are found" ON)
if(VC3D_PYTHON)
  add_subdirectory(python)
else()
  message(STATUS "vc3d: Python module off (VC3D_PYTHON=OFF)")
endif()
if(VC3D_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# The Makefile's `make demo` builds the targets named in its DEMO_TARGETS line: each must be a
# target of this project (one naming rule: a program's target is its executable's name), or the
# configure step fails here, so a renamed program cannot break `make demo` unnoticed.
if(VC3D_BUILD_TOOLS AND VC3D_BUILD_BENCH)
  file(STRINGS ${PROJECT_SOURCE_DIR}/Makefile vc3d_demo_line REGEX "^DEMO_TARGETS *=")
  if(NOT vc3d_demo_line)
    message(FATAL_ERROR "Makefile: no DEMO_TARGETS line; `make demo` builds the targets it names")
  endif()
  string(REGEX REPLACE "^DEMO_TARGETS *= *" "" vc3d_demo_targets "${vc3d_demo_line}")
  separate_arguments(vc3d_demo_targets)
  foreach(target IN LISTS vc3d_demo_targets)
    if(NOT TARGET ${target})
      message(FATAL_ERROR "Makefile: DEMO_TARGETS names '${target}', which is not a target of this "
        "project; expected one of the programs' names (vc3d-tools, vc3d-bench-*)")
    endif()
  endforeach()
endif()

# libFuzzer targets (tests/fuzz/, `make fuzz`): only in a clang build folder of their own.
option(VC3D_FUZZ "Build the libFuzzer targets of the readers (clang; see make fuzz)" OFF)
if(VC3D_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()

# Package export: find_package(vc3d CONFIG) from the build tree or an install prefix.
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/vc3dConfig.cmake.in
  ${PROJECT_BINARY_DIR}/vc3dConfig.cmake
  INSTALL_DESTINATION ${VC3D_CMAKE_INSTALL_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/vc3dConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
export(EXPORT vc3dTargets NAMESPACE vc3d:: FILE ${PROJECT_BINARY_DIR}/vc3dTargets.cmake)
install(EXPORT vc3dTargets NAMESPACE vc3d:: DESTINATION ${VC3D_CMAKE_INSTALL_DIR})
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/vc3d)
install(DIRECTORY configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/vc3d/configs)  # tools' recipes
install(FILES ${PROJECT_BINARY_DIR}/vc3dConfig.cmake ${PROJECT_BINARY_DIR}/vc3dConfigVersion.cmake
  DESTINATION ${VC3D_CMAKE_INSTALL_DIR})
