# vc3d::common: the few pieces every subsystem shares (durable atomic file output, the interrupt
# flag, the input-error type, the memory budget, the zip archive check of checkpoints, the version
# header). zlib (CRC-32 and inflate for the archive check) is private: no third-party type
# crosses its API.
find_package(ZLIB REQUIRED)
vc3d_add_library(common SOURCES src/atomic_file.cpp src/interrupt.cpp src/memory_budget.cpp
  src/zip_archive_check.cpp PRIVATE ZLIB::ZLIB)
# <vc3d/version.h> from project(VERSION), generated into the build tree.
configure_file(version.h.in ${PROJECT_BINARY_DIR}/include/vc3d/version.h @ONLY)
target_include_directories(vc3d_common PUBLIC $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>)
install(FILES ${PROJECT_BINARY_DIR}/include/vc3d/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vc3d)
