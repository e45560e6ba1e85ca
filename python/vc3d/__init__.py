"""vc3d from Python: vc3d's C++ library (docs/python.md).

Tensor ops take and return torch tensors; their gradients are vc3d's own C++ backward kernels:

    import torch, vc3d
    loss = vc3d.chamfer_distance(pred, target).mean()   # (B, N, 3), (B, M, 3) -> (B,)
    loss.backward()

- learning:  chamfer_distance, hausdorff_distance, directed_hausdorff_distance, f_score
- rendering: compute_weights, aggregate, deltas_from_lengths, transmittance, grid_encode,
             grid_encoding_rows
- geometry (NumPy arrays in and out): reconstruct, estimate_normals, read_points, read_mesh
  (.ply .pcd .xyz .pwn .off .obj by extension), read_ply, read_ply_mesh, write_ply

Bad arguments raise ValueError with the library's message; IO and numerical failures raise
RuntimeError.
"""

from collections import namedtuple as _namedtuple

# torch first: it loads libtorch and libtorch_python, whose tensor type vc3d's ops take.
import torch as _torch  # noqa: F401

from ._core import (  # noqa: F401
    __version__,
    aggregate,
    chamfer_distance,
    compute_weights,
    deltas_from_lengths,
    directed_hausdorff_distance,
    estimate_normals,
    grid_encode,
    grid_encoding_rows,
    hausdorff_distance,
    read_mesh,
    read_ply,
    read_ply_mesh,
    read_points,
    reconstruct,
    transmittance,
    write_ply,
)
from . import _core

FScore = _namedtuple("FScore", ["precision", "recall", "fscore"])
FScore.__doc__ = "Precision, recall and F-score, each (B,) or a scalar float64 tensor in [0, 1]."


def f_score(pred, ref, threshold, *, method="auto"):
    """F-score of pred (B, N, 3) or (N, 3) against ref (B, M, 3) or (M, 3) at `threshold`.

    A point counts when its nearest-neighbour distance (Euclidean, scene units) is below the
    threshold (Tatarchenko et al. 2019). Returns FScore(precision, recall, fscore), float64
    tensors, not differentiable. Raises ValueError when threshold is not finite and > 0 or a
    cloud is bad.
    """
    return FScore(*_core._f_score(pred, ref, threshold, method=method))


__all__ = [
    "__version__",
    "FScore",
    "aggregate",
    "chamfer_distance",
    "compute_weights",
    "deltas_from_lengths",
    "directed_hausdorff_distance",
    "estimate_normals",
    "f_score",
    "grid_encode",
    "grid_encoding_rows",
    "hausdorff_distance",
    "read_mesh",
    "read_ply",
    "read_ply_mesh",
    "read_points",
    "reconstruct",
    "transmittance",
    "write_ply",
]
