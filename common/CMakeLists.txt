# vc3d::common: the few pieces every subsystem shares (durable atomic file output, the interrupt
# flag, the input-error type, the memory budget, the version header). No third-party dependency.
vc3d_add_library(common SOURCES src/atomic_file.cpp src/interrupt.cpp src/memory_budget.cpp)
# <vc3d/version.h> from project(VERSION), generated into the build tree.
configure_file(version.h.in ${PROJECT_BINARY_DIR}/include/vc3d/version.h @ONLY)
target_include_directories(vc3d_common PUBLIC $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>)
install(FILES ${PROJECT_BINARY_DIR}/include/vc3d/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vc3d)
