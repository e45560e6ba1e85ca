"""Shared fixtures of the vc3d pytest suite (tests/python).

CTest runs it with the module's interpreter (/usr/bin/python3) and PYTHONPATH=<build>/python, and
passes VC3D_DATA_DIR, VC3D_EXAMPLES_DIR, VC3D_VERSION and VC3D_RECONSTRUCT_TOOL (tests/python/
CMakeLists.txt). Run by hand from the checkout:

    PYTHONPATH=build/python /usr/bin/python3 -m pytest -q tests/python
"""

import os
import pathlib

import pytest
import torch

_CHECKOUT = pathlib.Path(__file__).resolve().parents[2]

# One comparison tolerance per dtype (values against the double-precision references).
TOLERANCE = {torch.float64: 1e-12, torch.float32: 1e-5}


@pytest.fixture(scope="session")
def data_dir():
    return pathlib.Path(os.environ.get("VC3D_DATA_DIR", _CHECKOUT / "data"))


@pytest.fixture(scope="session")
def examples_dir():
    return pathlib.Path(os.environ.get("VC3D_EXAMPLES_DIR", _CHECKOUT / "examples" / "python"))


@pytest.fixture(scope="session")
def bunny_path(data_dir):
    path = data_dir / "bunny" / "bunny_3dvc_hw2_normals.ply"
    assert path.is_file(), f"shipped bunny missing: {path}"
    return path


@pytest.fixture
def generator():
    """A seeded generator per test, so each test draws the same numbers whatever runs before."""
    return torch.Generator().manual_seed(1234)


def assert_close(actual, expected, tol, what):
    """Fails naming the worst absolute error, where it is and both values there."""
    actual = torch.as_tensor(actual, dtype=torch.float64)
    expected = torch.as_tensor(expected, dtype=torch.float64)
    assert actual.shape == expected.shape, f"{what}: shape {tuple(actual.shape)} != {tuple(expected.shape)}"
    if actual.numel() == 0:
        return
    err = (actual - expected).abs()
    worst = int(err.reshape(-1).argmax())
    index, rest = [], worst
    for size in reversed(actual.shape):
        index.insert(0, rest % size)
        rest //= size
    scale = max(1.0, float(expected.abs().max()))
    assert float(err.reshape(-1)[worst]) <= tol * scale, (
        f"{what}: worst error {float(err.reshape(-1)[worst]):.3e} at {tuple(index)}: "
        f"{float(actual.reshape(-1)[worst])!r} vs {float(expected.reshape(-1)[worst])!r} (tolerance {tol * scale:.1e})")
