"""vc3d.chamfer_distance, hausdorff_distance, directed_hausdorff_distance and f_score against
brute-force references written with torch.cdist in double, their gradients against finite
differences (torch.autograd.gradcheck), and their errors."""

import math

import numpy as np
import pytest
import torch

import vc3d
from conftest import TOLERANCE, assert_close

METHODS = ["auto", "brute_force", "kd_tree"]


def reference_chamfer(x, y, squared=True):
    """CD(x, y) = mean_i min_j d(x_i, y_j) + mean_j min_i d(y_j, x_i), all pairs, in double."""
    d = torch.cdist(x.double(), y.double())
    if squared:
        d = d ** 2
    return d.min(-1).values.mean(-1) + d.min(-2).values.mean(-1)


def reference_hausdorff(x, y):
    d = torch.cdist(x.double(), y.double())
    return torch.maximum(d.min(-1).values.amax(-1), d.min(-2).values.amax(-1))


def reference_directed_hausdorff(x, y):
    return torch.cdist(x.double(), y.double()).min(-1).values.amax(-1)


def reference_f_score(pred, ref, threshold):
    d = torch.cdist(pred.double(), ref.double())
    precision = (d.min(-1).values < threshold).double().mean(-1)
    recall = (d.min(-2).values < threshold).double().mean(-1)
    denominator = precision + recall
    fscore = torch.where(denominator > 0, 2 * precision * recall / denominator.clamp_min(1e-300),
                         torch.zeros_like(denominator))
    return precision, recall, fscore


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
@pytest.mark.parametrize("squared", [True, False])
def test_chamfer_matches_brute_force(method, dtype, squared, generator):
    # 3 x 300 x 250 points: 75,000 pairs per item, above the brute-force/kd-tree crossover (2^16),
    # so 'auto' takes the kd-tree here and the small case below takes brute force.
    for b, n, m in [(3, 300, 250), (2, 17, 5)]:
        x = torch.rand(b, n, 3, generator=generator, dtype=torch.float64).to(dtype)
        y = torch.rand(b, m, 3, generator=generator, dtype=torch.float64).to(dtype)
        out = vc3d.chamfer_distance(x, y, squared, method=method)
        assert out.shape == (b,) and out.dtype == dtype
        assert_close(out, reference_chamfer(x, y, squared), TOLERANCE[dtype], f"chamfer {b}x{n}x{m}")


def test_unbatched_clouds_give_a_scalar(generator):
    x = torch.rand(40, 3, generator=generator, dtype=torch.float64)
    y = torch.rand(30, 3, generator=generator, dtype=torch.float64)
    for op, ref in [(vc3d.chamfer_distance, reference_chamfer), (vc3d.hausdorff_distance, reference_hausdorff)]:
        out = op(x, y)
        assert out.dim() == 0
        assert_close(out, ref(x, y), TOLERANCE[torch.float64], op.__name__)


def test_identical_and_one_point_clouds():
    x = torch.tensor([[[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]]], dtype=torch.float64)
    assert vc3d.chamfer_distance(x, x).item() == 0.0
    assert vc3d.hausdorff_distance(x, x).item() == 0.0
    # One point each, 3-4-0 apart: CD = 25 + 25 (squared), 5 + 5 (not squared), HD = 5.
    a = torch.tensor([[0.0, 0.0, 0.0]], dtype=torch.float64)
    b = torch.tensor([[3.0, 4.0, 0.0]], dtype=torch.float64)
    assert vc3d.chamfer_distance(a, b).item() == 50.0
    assert vc3d.chamfer_distance(a, b, squared=False).item() == 10.0
    assert vc3d.hausdorff_distance(a, b).item() == 5.0


@pytest.mark.parametrize("method", METHODS)
def test_hausdorff_matches_brute_force(method, generator):
    x = torch.rand(2, 300, 3, generator=generator, dtype=torch.float64)
    y = torch.rand(2, 260, 3, generator=generator, dtype=torch.float64) * 1.3
    assert_close(vc3d.hausdorff_distance(x, y, method=method), reference_hausdorff(x, y), 1e-12, "hausdorff")
    assert_close(vc3d.directed_hausdorff_distance(x, y, method=method), reference_directed_hausdorff(x, y),
                 1e-12, "directed hausdorff")
    assert_close(vc3d.directed_hausdorff_distance(y, x, method=method), reference_directed_hausdorff(y, x),
                 1e-12, "directed hausdorff, swapped")


def test_f_score_matches_brute_force(generator):
    pred = torch.rand(3, 200, 3, generator=generator, dtype=torch.float64)
    ref = torch.rand(3, 150, 3, generator=generator, dtype=torch.float64)
    got = vc3d.f_score(pred, ref, 0.08)
    assert isinstance(got, vc3d.FScore)
    for name, g, r in zip(got._fields, got, reference_f_score(pred, ref, 0.08)):
        assert g.dtype == torch.float64
        assert_close(g, r, 1e-15, f"f_score {name}")
    # Far apart: nothing within the threshold, F = 0 (not 0/0).
    far = vc3d.f_score(pred, ref + 10.0, 0.08)
    assert float(far.fscore.abs().sum()) == 0.0


def test_chamfer_gradient_matches_brute_force(generator):
    x = torch.rand(2, 300, 3, generator=generator, dtype=torch.float64, requires_grad=True)
    y = torch.rand(2, 280, 3, generator=generator, dtype=torch.float64, requires_grad=True)
    vc3d.chamfer_distance(x, y).sum().backward()
    xr, yr = x.detach().clone().requires_grad_(), y.detach().clone().requires_grad_()
    reference_chamfer(xr, yr).sum().backward()
    assert_close(x.grad, xr.grad, 1e-12, "d CD / d x")
    assert_close(y.grad, yr.grad, 1e-12, "d CD / d y")


def test_backward_is_vc3d_cpp_node(generator):
    x = torch.rand(1, 10, 3, generator=generator, requires_grad=True)
    y = torch.rand(1, 12, 3, generator=generator)
    out = vc3d.chamfer_distance(x, y)
    # vc3d's C++ torch::autograd::Function, not a Python Function or a graph of torch ops.
    name = out.grad_fn.name()
    assert name.startswith("torch::autograd::CppNode<vc3d::learning::") and "ChamferFunction" in name, name
    assert "HausdorffFunction" in vc3d.hausdorff_distance(x, y).grad_fn.name()


@pytest.mark.parametrize("method", ["brute_force", "kd_tree"])
def test_gradcheck_distances(method, generator):
    # Clouds in general position (no ties within the finite-difference step).
    x = torch.rand(2, 9, 3, generator=generator, dtype=torch.float64, requires_grad=True)
    y = torch.rand(2, 7, 3, generator=generator, dtype=torch.float64, requires_grad=True)
    for squared in (True, False):
        assert torch.autograd.gradcheck(
            lambda a, b: vc3d.chamfer_distance(a, b, squared, method=method), (x, y), eps=1e-6, atol=1e-7)
    assert torch.autograd.gradcheck(lambda a, b: vc3d.hausdorff_distance(a, b, method=method), (x, y),
                                    eps=1e-6, atol=1e-7)
    assert torch.autograd.gradcheck(lambda a, b: vc3d.directed_hausdorff_distance(a, b, method=method), (x, y),
                                    eps=1e-6, atol=1e-7)


def test_large_cloud_is_exact():
    # 10,000 x 10,000 points (1e8 pairs): the kd-tree gives the brute-force value.
    g = torch.Generator().manual_seed(7)
    x = torch.rand(10000, 3, generator=g, dtype=torch.float64)
    y = torch.rand(10000, 3, generator=g, dtype=torch.float64)
    got = vc3d.chamfer_distance(x, y, method="kd_tree").item()
    bf = vc3d.chamfer_distance(x, y, method="brute_force").item()
    assert got == pytest.approx(bf, rel=1e-12, abs=0)


BAD_CLOUDS = [
    ("wrong last axis", torch.zeros(5, 2)),
    ("4 axes", torch.zeros(1, 1, 5, 3)),
    ("integer dtype", torch.zeros(5, 3, dtype=torch.int64)),
    ("empty", torch.zeros(0, 3)),
    ("nan", torch.tensor([[0.0, math.nan, 0.0]])),
    ("inf", torch.tensor([[0.0, 0.0, math.inf]])),
]


@pytest.mark.parametrize("what,bad", BAD_CLOUDS, ids=[b[0] for b in BAD_CLOUDS])
@pytest.mark.parametrize("op", ["chamfer_distance", "hausdorff_distance", "directed_hausdorff_distance"])
def test_bad_clouds_raise_value_error(what, bad, op):
    good = torch.zeros(4, 3)
    fn = getattr(vc3d, op)
    with pytest.raises(ValueError):
        fn(bad, good)
    with pytest.raises(ValueError):
        fn(good, bad)


def test_mismatched_pairs_raise_value_error():
    with pytest.raises(ValueError):  # batched with unbatched
        vc3d.chamfer_distance(torch.zeros(2, 4, 3), torch.zeros(4, 3))
    with pytest.raises(ValueError):  # batch sizes differ
        vc3d.chamfer_distance(torch.zeros(2, 4, 3), torch.zeros(3, 4, 3))
    with pytest.raises(ValueError):  # dtypes differ
        vc3d.chamfer_distance(torch.zeros(4, 3), torch.zeros(4, 3, dtype=torch.float64))
    with pytest.raises(ValueError, match="method"):
        vc3d.chamfer_distance(torch.zeros(4, 3), torch.zeros(4, 3), method="octree")
    for threshold in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError):
            vc3d.f_score(torch.zeros(4, 3), torch.zeros(4, 3), threshold)


def test_non_tensors_raise_type_error():
    with pytest.raises(TypeError):
        vc3d.chamfer_distance(np.zeros((4, 3)), np.zeros((4, 3)))
    with pytest.raises(TypeError):
        vc3d.chamfer_distance(torch.zeros(4, 3))


def test_error_message_names_the_argument():
    with pytest.raises(ValueError) as info:
        vc3d.chamfer_distance(torch.zeros(5, 2), torch.zeros(4, 3))
    assert "x" in str(info.value) and "Exception raised from" not in str(info.value)
