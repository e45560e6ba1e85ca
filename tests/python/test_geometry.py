"""vc3d.read_ply / read_ply_mesh / write_ply round trips, estimate_normals and reconstruct, the
reconstruction binding against vc3d-reconstruct's mesh on the shipped bunny, and errors."""

import os
import subprocess

import numpy as np
import pytest
import torch

import vc3d


def sphere_points(n, seed=3):
    p = np.random.default_rng(seed).normal(size=(n, 3))
    return p / np.linalg.norm(p, axis=1, keepdims=True)


def test_read_bunny(bunny_path):
    cloud = vc3d.read_ply(bunny_path)
    assert set(cloud) == {"points", "normals"}
    assert cloud["points"].shape == (16384, 3) and cloud["points"].dtype == np.float64
    assert cloud["normals"].shape == (16384, 3)
    # The file's normals are not all unit length; read_ply normalises them.
    np.testing.assert_allclose(np.linalg.norm(cloud["normals"], axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("binary", [True, False])
def test_point_cloud_round_trip(tmp_path, binary):
    rng = np.random.default_rng(0)
    points = rng.normal(size=(100, 3))
    normals = sphere_points(100)
    colors = rng.integers(0, 256, size=(100, 3)) / 255.0  # 8-bit colours survive exactly
    path = tmp_path / "cloud.ply"
    vc3d.write_ply(path, points, normals, colors, binary=binary, float32=False)
    back = vc3d.read_ply(str(path))  # str and pathlib paths both work
    np.testing.assert_array_equal(back["points"], points) if binary else \
        np.testing.assert_allclose(back["points"], points, rtol=1e-15)
    np.testing.assert_allclose(back["normals"], normals, atol=1e-15)
    np.testing.assert_allclose(back["colors"], colors, atol=1e-15)
    assert "normals" not in vc3d.read_ply(_write_points_only(tmp_path, points))


@pytest.mark.parametrize("ext", ["ply", "pcd", "xyz", "off", "obj"])
def test_every_point_format_round_trips_at_float_precision(tmp_path, ext):
    rng = np.random.default_rng(1)
    points = rng.normal(size=(50, 3))
    normals = sphere_points(50)
    vc3d.write_ply(tmp_path / "c.ply", points, normals)  # float32 by default
    reference = vc3d.read_ply(tmp_path / "c.ply")
    np.testing.assert_array_equal(reference["points"], points.astype(np.float32).astype(np.float64))
    if ext != "ply":
        # The same float values written by NumPy as XYZ, NOFF, OBJ and binary PCD text/bytes.
        if ext == "xyz":
            np.savetxt(tmp_path / "c.xyz", np.hstack([reference["points"], reference["normals"]]), fmt="%.9g")
        elif ext == "off":
            with open(tmp_path / "c.off", "w") as f:
                f.write("NOFF\n%d 0 0\n" % len(points))
                np.savetxt(f, np.hstack([reference["points"], reference["normals"]]), fmt="%.9g")
        elif ext == "obj":
            with open(tmp_path / "c.obj", "w") as f:
                np.savetxt(f, reference["points"], fmt="v %.9g %.9g %.9g")
                np.savetxt(f, reference["normals"], fmt="vn %.9g %.9g %.9g")
        else:
            with open(tmp_path / "c.pcd", "wb") as f:
                f.write(b"VERSION 0.7\nFIELDS x y z nx ny nz\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\n"
                        b"COUNT 1 1 1 1 1 1\nWIDTH %d\nHEIGHT 1\nPOINTS %d\nDATA binary\n" % (len(points), len(points)))
                f.write(np.hstack([reference["points"], reference["normals"]]).astype("<f4").tobytes())
    back = vc3d.read_points(tmp_path / ("c." + ext))
    np.testing.assert_allclose(back["points"], reference["points"], atol=1e-7)
    np.testing.assert_allclose(back["normals"], reference["normals"], atol=1e-7)
    with pytest.raises(ValueError, match="extension"):
        vc3d.read_points(tmp_path / "c.las")


def test_read_points_tells_colour_columns_and_reports_what_it_decided(tmp_path):
    # Agisoft's and CloudCompare's x y z r g b (0-255): colours, never normals, with a note.
    (tmp_path / "rgb.xyz").write_text("0 0 0 255 0 0\n1 0 0 0 128 0\n0 1 0 0 0 255\n")
    cloud = vc3d.read_points(tmp_path / "rgb.xyz")
    assert "normals" not in cloud
    np.testing.assert_allclose(cloud["colors"][1], [0, 128 / 255, 0])
    assert any("x y z r g b" in n for n in cloud["notes"])
    # Leica's PTS: a count line, then x y z intensity r g b.
    (tmp_path / "scan.pts").write_text("2\n0 0 0 -5 255 0 0\n1 0 0 7 0 0 255\n")
    scan = vc3d.read_points(tmp_path / "scan.pts")
    np.testing.assert_allclose(scan["quality"], [-5, 7])
    np.testing.assert_allclose(scan["colors"][1], [0, 0, 1])


def _write_points_only(tmp_path, points):
    path = tmp_path / "points_only.ply"
    vc3d.write_ply(path, torch.from_numpy(points))  # torch tensors convert too
    return path


def test_mesh_round_trip(tmp_path):
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    vc3d.write_ply(tmp_path / "tet.ply", vertices, faces=faces)
    v, f = vc3d.read_ply_mesh(tmp_path / "tet.ply")
    np.testing.assert_array_equal(v, vertices)
    np.testing.assert_array_equal(f, faces)
    assert f.dtype == np.int32


def test_io_errors(tmp_path):
    with pytest.raises(RuntimeError, match="missing.ply"):
        vc3d.read_ply(tmp_path / "missing.ply")
    (tmp_path / "junk.ply").write_bytes(b"not a ply file\n")
    with pytest.raises(RuntimeError):
        vc3d.read_ply(tmp_path / "junk.ply")
    with pytest.raises(ValueError, match="points"):
        vc3d.write_ply(tmp_path / "x.ply", np.zeros((4, 2)))
    with pytest.raises(ValueError):  # normals of another size
        vc3d.write_ply(tmp_path / "x.ply", np.zeros((4, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError):  # non-finite
        vc3d.write_ply(tmp_path / "x.ply", np.full((4, 3), np.nan))
    with pytest.raises(ValueError):  # face index out of range
        vc3d.write_ply(tmp_path / "x.ply", np.zeros((3, 3)), faces=np.array([[0, 1, 3]]))
    with pytest.raises(ValueError, match="points"):
        vc3d.write_ply(tmp_path / "x.ply", "not numbers")


def test_estimate_normals_on_a_sphere():
    points = sphere_points(2000)
    normals = vc3d.estimate_normals(points)
    assert normals.shape == (2000, 3)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-9)
    # Outward and close to the radial direction.
    cosines = np.sum(normals * points, axis=1)
    assert cosines.min() > 0.9, cosines.min()
    with pytest.raises(ValueError):
        vc3d.estimate_normals(points[:2])
    with pytest.raises(ValueError):
        vc3d.estimate_normals(points, k=1)


def test_reconstruct_sphere():
    points = sphere_points(3000)
    vertices, faces = vc3d.reconstruct(points, points, degree=1, resolution=32)
    assert vertices.dtype == np.float64 and faces.dtype == np.int32
    assert len(faces) > 500 and faces.min() >= 0 and faces.max() < len(vertices)
    radii = np.linalg.norm(vertices, axis=1)
    assert abs(radii.mean() - 1.0) < 0.02 and radii.std() < 0.02, (radii.mean(), radii.std())
    # Without normals they are estimated; the surface is the same sphere.
    vertices2, _ = vc3d.reconstruct(points, None, resolution=32)
    assert abs(np.linalg.norm(vertices2, axis=1).mean() - 1.0) < 0.02


def test_reconstruct_errors():
    points = sphere_points(500)
    with pytest.raises(ValueError, match="method"):
        vc3d.reconstruct(points, points, method="marching-squares")
    with pytest.raises(ValueError):
        vc3d.reconstruct(points, points, degree=3)
    with pytest.raises(ValueError, match="basis"):
        vc3d.reconstruct(points, points, basis="plane")
    with pytest.raises(ValueError):
        vc3d.reconstruct(points, points, resolution=0)
    with pytest.raises(ValueError, match="normals"):
        vc3d.reconstruct(points, points[:10])


def test_reconstruct_equals_the_tool_on_the_bunny(bunny_path, tmp_path):
    tool = os.environ.get("VC3D_RECONSTRUCT_TOOL")
    if not tool:
        pytest.skip("VC3D_RECONSTRUCT_TOOL not set (CTest sets it when vc3d-reconstruct is built)")
    resolution = 64
    subprocess.run([tool, "--input", str(bunny_path), "--degree", "1", "--resolution", str(resolution),
                    "--set", "images.size=64", "--output-dir", str(tmp_path / "run")],
                   check=True, capture_output=True)
    tool_vertices, tool_faces = vc3d.read_ply_mesh(tmp_path / "run" / "mesh.ply")
    cloud = vc3d.read_ply(bunny_path)
    vertices, faces = vc3d.reconstruct(cloud["points"], cloud["normals"], degree=1, resolution=resolution)
    assert len(faces) > 5000
    np.testing.assert_array_equal(faces, tool_faces)
    # The tool writes float32 PLY: its vertices are the binding's, rounded to float.
    np.testing.assert_array_equal(vertices.astype(np.float32).astype(np.float64), tool_vertices)
