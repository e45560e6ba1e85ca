#pragma once
// The parts of the extension module vc3d._core, one function per source file.
//
// Errors, the same in every part: std::invalid_argument -> ValueError and std::runtime_error ->
// RuntimeError (pybind11's own translation), and the c10::Error of a tensor op's argument checks
// (TORCH_CHECK) -> ValueError, with the library's message; nothing aborts the interpreter.

#include <pybind11/pybind11.h>

namespace vc3d::python {

/// chamfer_distance, hausdorff_distance, directed_hausdorff_distance, f_score, compute_weights,
/// aggregate, deltas_from_lengths, transmittance, grid_encode, grid_encoding_rows (ops.cpp).
void bind_ops(pybind11::module_& m);

/// reconstruct, estimate_normals, read_ply, read_ply_mesh, write_ply (geometry.cpp).
void bind_geometry(pybind11::module_& m);

}  // namespace vc3d::python
