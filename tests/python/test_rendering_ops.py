"""vc3d.compute_weights, aggregate, deltas_from_lengths, transmittance and grid_encode against
slow references in double (per-ray loops, per-point trilinear interpolation), gradcheck, errors."""

import math

import pytest
import torch

import vc3d
from conftest import assert_close


def reference_weights(deltas, densities):
    """w_i = T_i (1 - exp(-sigma_i delta_i)), T_i = prod_{j<i} exp(-sigma_j delta_j): a loop per ray."""
    d = deltas.double().reshape(-1, deltas.shape[-1])
    s = densities.double().reshape(-1, deltas.shape[-1])
    out = torch.zeros_like(d)
    for r in range(d.shape[0]):
        t = 1.0
        for i in range(d.shape[1]):
            a = 1.0 - math.exp(-float(s[r, i]) * float(d[r, i]))
            out[r, i] = t * a
            t *= 1.0 - a
    return out.reshape(deltas.shape)


@pytest.mark.parametrize("backend", ["auto", "fused", "torch_ops"])
def test_compute_weights_matches_loop(backend, generator):
    deltas = torch.rand(4, 3, 16, generator=generator, dtype=torch.float64) * 0.2
    deltas[..., -1] = 1e10
    densities = torch.rand(4, 3, 16, generator=generator, dtype=torch.float64) * 5
    densities[0, 0] = 0.0  # an empty ray: all weights 0
    w = vc3d.compute_weights(deltas, densities, backend=backend)
    assert w.shape == deltas.shape
    assert_close(w, reference_weights(deltas, densities), 1e-12, f"weights ({backend})")
    assert float(w[0, 0].abs().sum()) == 0.0
    if backend == "fused":  # the C++ kernel's own backward
        assert "WeightsFunction" in vc3d.compute_weights(deltas, densities.requires_grad_(), backend=backend).grad_fn.name()


@pytest.mark.parametrize("backend", ["fused", "torch_ops"])
def test_gradcheck_compute_weights(backend, generator):
    deltas = (torch.rand(3, 6, generator=generator, dtype=torch.float64) * 0.5).requires_grad_()
    densities = (torch.rand(3, 6, generator=generator, dtype=torch.float64) * 3).requires_grad_()
    assert torch.autograd.gradcheck(lambda d, s: vc3d.compute_weights(d, s, backend=backend),
                                    (deltas, densities), eps=1e-6, atol=1e-8)


def test_aggregate_and_gradcheck(generator):
    w = torch.rand(2, 5, 7, generator=generator, dtype=torch.float64, requires_grad=True)
    v = torch.rand(2, 5, 7, 3, generator=generator, dtype=torch.float64, requires_grad=True)
    assert_close(vc3d.aggregate(w, v), torch.einsum("...s,...sc->...c", w, v), 1e-14, "aggregate")
    assert torch.autograd.gradcheck(vc3d.aggregate, (w, v), eps=1e-6, atol=1e-8)


def test_deltas_and_transmittance():
    t = torch.tensor([[0.0, 0.5, 1.5, 4.0]], dtype=torch.float64)
    assert vc3d.deltas_from_lengths(t).tolist() == [[0.5, 1.0, 2.5, 1e10]]
    assert vc3d.deltas_from_lengths(t, last_delta=7.0).tolist() == [[0.5, 1.0, 2.5, 7.0]]
    # The course's Figure 1: 2 m at sigma 3, 1 m at 10, 3 m at 5 -> exp(-31).
    got = vc3d.transmittance(torch.tensor([3.0, 10.0, 5.0], dtype=torch.float64),
                             torch.tensor([2.0, 1.0, 3.0], dtype=torch.float64))
    assert got.item() == pytest.approx(math.exp(-31), rel=1e-14)


def test_rendering_ops_raise_value_error():
    with pytest.raises(ValueError):  # shapes differ
        vc3d.compute_weights(torch.zeros(2, 4), torch.zeros(2, 5))
    with pytest.raises(ValueError, match="backend"):
        vc3d.compute_weights(torch.zeros(2, 4), torch.zeros(2, 4), backend="cuda")
    with pytest.raises(ValueError):
        vc3d.aggregate(torch.zeros(2, 4), torch.zeros(2, 5, 3))


# --- grid encoding -----------------------------------------------------------------------------

PRIME1, PRIME2 = 2654435761, 805459861


def grid_levels(n_levels, log2_table_size, base_resolution, max_resolution):
    """(resolution, offset, rows, hashed) per level, as documented in grid_encoding.h."""
    growth = math.exp((math.log(max_resolution) - math.log(base_resolution)) / (n_levels - 1)) if n_levels > 1 else 1
    table, offset, levels = 1 << log2_table_size, 0, []
    for level in range(n_levels):
        r = max_resolution if level == n_levels - 1 else int(math.floor(base_resolution * growth ** level + 1e-6))
        dense = (r + 1) ** 3
        rows = table if dense > table else dense
        levels.append((r, offset, rows, dense > table))
        offset += rows
    return levels


def reference_grid_encode(points, table, **options):
    """Per point and level: trilinear interpolation of the 8 cell-corner rows, dense or hashed index."""
    levels = grid_levels(options["n_levels"], options["log2_table_size"], options["base_resolution"],
                         options["max_resolution"])
    f = table.shape[1]
    out = torch.zeros(points.shape[0], len(levels) * f, dtype=torch.float64)
    for n, p in enumerate(points.double().clamp(0, 1).tolist()):
        for level, (r, offset, rows, hashed) in enumerate(levels):
            q = [c * r for c in p]
            cell = [min(max(int(math.floor(c)), 0), r - 1) for c in q]
            frac = [q[d] - cell[d] for d in range(3)]
            for corner in range(8):
                b = [(corner >> d) & 1 for d in range(3)]
                c = [cell[d] + b[d] for d in range(3)]
                weight = math.prod(frac[d] if b[d] else 1 - frac[d] for d in range(3))
                if hashed:
                    index = (c[0] ^ ((c[1] * PRIME1) & 0xFFFFFFFF) ^ ((c[2] * PRIME2) & 0xFFFFFFFF)) % rows
                else:
                    index = c[0] + (r + 1) * (c[1] + (r + 1) * c[2])
                out[n, level * f:(level + 1) * f] += weight * table[offset + index].double()
    return out


# Three levels at 4, 8, 16 cells; 2^9 rows: the first two are dense, the finest is hashed.
SMALL = dict(n_levels=3, n_features=2, log2_table_size=9, base_resolution=4, max_resolution=16)


def test_grid_encoding_rows():
    assert vc3d.grid_encoding_rows(**SMALL) == 125 + 512 + 512 == sum(l[2] for l in grid_levels(3, 9, 4, 16))
    assert vc3d.grid_encoding_rows() == sum(l[2] for l in grid_levels(8, 16, 16, 256))


def test_grid_encode_matches_reference(generator):
    rows = vc3d.grid_encoding_rows(**SMALL)
    table = torch.randn(rows, 2, generator=generator, dtype=torch.float64)
    points = torch.rand(50, 3, generator=generator, dtype=torch.float64)
    points[0] = torch.tensor([0.0, 1.0, 0.5], dtype=torch.float64)  # on the cube's faces
    points[1] = torch.tensor([-0.2, 1.3, 0.5], dtype=torch.float64)  # outside: clamped
    out = vc3d.grid_encode(points, table, **SMALL)
    assert out.shape == (50, 6) and out.dtype == torch.float64
    assert_close(out, reference_grid_encode(points, table, **SMALL), 1e-12, "grid_encode")


def test_gradcheck_grid_encode(generator):
    rows = vc3d.grid_encoding_rows(**SMALL)
    table = torch.randn(rows, 2, generator=generator, dtype=torch.float64, requires_grad=True)
    # Points away from cell faces at every level (cells of 1/16): finite differences stay in a cell.
    points = ((torch.randint(1, 15, (6, 3), generator=generator).double()
               + 0.25 + 0.5 * torch.rand(6, 3, generator=generator, dtype=torch.float64)) / 16).requires_grad_()
    assert torch.autograd.gradcheck(lambda p, t: vc3d.grid_encode(p, t, **SMALL), (points, table),
                                    eps=1e-6, atol=1e-7)


def test_grid_encode_raises_value_error():
    rows = vc3d.grid_encoding_rows(**SMALL)
    with pytest.raises(ValueError):  # table with the wrong number of rows
        vc3d.grid_encode(torch.rand(4, 3), torch.zeros(rows - 1, 2), **SMALL)
    with pytest.raises(ValueError):  # points not (N, 3)
        vc3d.grid_encode(torch.rand(4, 2), torch.zeros(rows, 2), **SMALL)
    with pytest.raises(ValueError):  # option out of range
        vc3d.grid_encode(torch.rand(4, 3), torch.zeros(rows, 2), **dict(SMALL, n_levels=0))
    with pytest.raises(ValueError):
        vc3d.grid_encoding_rows(log2_table_size=-3)
