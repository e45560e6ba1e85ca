#pragma once
// Private to vc3d::rendering: a checked reader of NumPy's .npy format for the one case captures
// need, a 2-D float array (LLFF's poses_bounds.npy). Written here rather than with xtensor's
// xt::load_npy: the format is a magic string, a Python-dict header and raw data, and a reader of
// untrusted files must check the header's shape against the file size before allocating and
// name what was wrong (xt::load_npy throws "io error: failed reading file" for any fault).
// Format: https://numpy.org/doc/stable/reference/generated/numpy.lib.format.html (docs/nerf.md).
#include <cstdint>
#include <filesystem>
#include <string>

#include <torch/types.h>

namespace vc3d::rendering::nerf::detail {

/// The (rows, cols) array of `path` as float64: format version 1, 2 or 3, dtype '<f8', '<f4'
/// (or '|f8'...: little endian or byte order irrelevant), C order, a 2-D shape. Throws
/// vc3d::InputError naming the file and what was found for anything else: no magic string, a
/// header that is not a dict with descr, fortran_order and shape, another dtype or rank, Fortran
/// order, or data shorter or longer than the shape.
torch::Tensor read_npy_matrix(const std::filesystem::path& path);

/// The same from the bytes of a file (`what` names it in messages); for the fuzz target.
torch::Tensor parse_npy_matrix(const std::string& bytes, const std::string& what);

}  // namespace vc3d::rendering::nerf::detail
