"""The package itself: version, exports, examples."""

import os
import runpy
import subprocess
import sys

import numpy as np

import vc3d


def test_version_is_cmake_project_version():
    assert vc3d.__version__ == os.environ.get("VC3D_VERSION", vc3d.__version__)
    assert all(part.isdigit() for part in vc3d.__version__.split("."))


def test_exports_have_docstrings():
    for name in vc3d.__all__:
        if name != "__version__":
            assert getattr(vc3d, name).__doc__, name


def test_training_example_lowers_its_loss(examples_dir):
    train = runpy.run_path(str(examples_dir / "train_point_decoder.py"))["train"]
    losses = train(steps=80, n_points=256)
    assert all(np.isfinite(losses))
    assert losses[-1] < 0.25 * losses[0], (losses[0], losses[-1])


def test_reconstruction_example(examples_dir, bunny_path, tmp_path):
    out = tmp_path / "bunny_mesh.ply"
    subprocess.run([sys.executable, str(examples_dir / "reconstruct_ply.py"), str(bunny_path), str(out),
                    "--resolution", "48"], check=True, capture_output=True)
    vertices, faces = vc3d.read_ply_mesh(out)
    assert len(faces) > 2000 and faces.max() < len(vertices)
