# vc3d::common: the few pieces every subsystem shares (atomic file output). No third-party dependency.
vc3d_add_library(common SOURCES src/atomic_file.cpp)
