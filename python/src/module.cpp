// The extension module vc3d._core: the tensor ops (ops.cpp) and the geometry pipeline
// (geometry.cpp). The package vc3d (python/vc3d/__init__.py) re-exports it.
#include <pybind11/pybind11.h>

#include "bindings.h"

PYBIND11_MODULE(_core, m) {
  m.doc() = "vc3d's C++ library: point-set distances, rendering ops, surface reconstruction";
  m.attr("__version__") = VC3D_PYTHON_VERSION;
  vc3d::python::bind_ops(m);
  vc3d::python::bind_geometry(m);
}
