#!/usr/bin/env python3
"""Writes a Blender-format NeRF dataset (transforms_{train,test}.json) as a real capture would
come: a nerfstudio transforms.json, or a COLMAP sparse model (text or binary), beside links to the
original images. Used to check that vc3d-nerf reads the three layouts alike (docs/nerf.md).

  blender_to_capture.py BLENDER_DIR OUT_DIR --layout nerfstudio|colmap-text|colmap-bin
                        [--max-views N] [--splits train,test]

Images are linked, not copied, under zero-padded names (r_7.png -> r_007.png) so that sorting by
name keeps the Blender order. nerfstudio: fl_x = fl_y = 0.5 W / tan(camera_angle_x / 2),
cx = W / 2, cy = H / 2, the split in train_filenames / test_filenames. COLMAP: one PINHOLE camera;
each image's world-to-camera pose in OpenCV axes (the Blender camera's Y and Z flipped),
quaternion (qw, qx, qy, qz); images/<split>_r_NNN.png; test_images.txt naming the test split.
Standard library only.
"""
import argparse
import json
import math
import os
import struct
import sys


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        sys.exit(f"{path}: not a PNG")
    return struct.unpack(">II", head[16:24])


def quaternion(r):
    """Unit quaternion (w, x, y, z), w >= 0, of a 3x3 rotation (Shepperd's method)."""
    tr = r[0][0] + r[1][1] + r[2][2]
    if tr > 0:
        s = 2 * math.sqrt(tr + 1)
        q = [0.25 * s, (r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s]
    elif r[0][0] > r[1][1] and r[0][0] > r[2][2]:
        s = 2 * math.sqrt(1 + r[0][0] - r[1][1] - r[2][2])
        q = [(r[2][1] - r[1][2]) / s, 0.25 * s, (r[0][1] + r[1][0]) / s, (r[0][2] + r[2][0]) / s]
    elif r[1][1] > r[2][2]:
        s = 2 * math.sqrt(1 + r[1][1] - r[0][0] - r[2][2])
        q = [(r[0][2] - r[2][0]) / s, (r[0][1] + r[1][0]) / s, 0.25 * s, (r[1][2] + r[2][1]) / s]
    else:
        s = 2 * math.sqrt(1 + r[2][2] - r[0][0] - r[1][1])
        q = [(r[1][0] - r[0][1]) / s, (r[0][2] + r[2][0]) / s, (r[1][2] + r[2][1]) / s, 0.25 * s]
    n = math.sqrt(sum(v * v for v in q))
    q = [v / n for v in q]
    return q if q[0] >= 0 else [-v for v in q]


def world_to_camera_opencv(c2w):
    """(q, t) with X_cam = R(q) X + t, OpenCV axes, from an OpenGL camera-to-world matrix."""
    r_cv = [[c2w[i][0], -c2w[i][1], -c2w[i][2]] for i in range(3)]  # flip camera Y and Z
    r_w2c = [[r_cv[j][i] for j in range(3)] for i in range(3)]
    centre = [c2w[i][3] for i in range(3)]
    t = [-sum(r_w2c[i][k] * centre[k] for k in range(3)) for i in range(3)]
    return quaternion(r_w2c), t


def read_views(root, splits, max_views):
    views, angle, size = [], None, None
    for split in splits:
        with open(os.path.join(root, f"transforms_{split}.json")) as f:
            doc = json.load(f)
        angle = doc["camera_angle_x"]
        frames = doc["frames"][: max_views or None]
        width = len(str(len(doc["frames"]) - 1))
        for i, fr in enumerate(frames):
            rel = fr["file_path"]
            rel = rel[2:] if rel.startswith("./") else rel
            if not os.path.splitext(rel)[1]:
                rel += ".png"
            src = os.path.abspath(os.path.join(root, rel))
            if size is None:
                size = png_size(src)
            stem = os.path.splitext(os.path.basename(rel))[0]
            prefix, _, number = stem.rpartition("_")
            name = f"{prefix}_{int(number):0{width}d}.png" if number.isdigit() else stem + ".png"
            views.append({"split": split, "src": src, "name": name, "c2w": fr["transform_matrix"]})
    return views, angle, size


def link(src, dst):
    os.makedirs(os.path.dirname(dst), exist_ok=True)
    if os.path.lexists(dst):
        os.remove(dst)
    os.symlink(src, dst)


def write_nerfstudio(out, views, angle, size):
    w, h = size
    f = 0.5 * w / math.tan(0.5 * angle)
    doc = {"camera_model": "OPENCV", "fl_x": f, "fl_y": f, "cx": 0.5 * w, "cy": 0.5 * h,
           "w": w, "h": h, "k1": 0.0, "k2": 0.0, "p1": 0.0, "p2": 0.0, "frames": []}
    for v in views:
        rel = f"{v['split']}/{v['name']}"
        link(v["src"], os.path.join(out, rel))
        doc["frames"].append({"file_path": rel, "transform_matrix": v["c2w"]})
        doc.setdefault(f"{v['split']}_filenames", []).append(rel)
    with open(os.path.join(out, "transforms.json"), "w") as fh:
        json.dump(doc, fh, indent=1)


def write_colmap(out, views, angle, size, binary):
    w, h = size
    f = 0.5 * w / math.tan(0.5 * angle)
    sparse = os.path.join(out, "sparse", "0")
    os.makedirs(sparse, exist_ok=True)
    names = []
    for v in views:
        names.append(f"{v['split']}_{v['name']}")
        link(v["src"], os.path.join(out, "images", names[-1]))
    with open(os.path.join(out, "test_images.txt"), "w") as fh:
        fh.writelines(n + "\n" for n, v in zip(names, views) if v["split"] == "test")
    poses = [world_to_camera_opencv(v["c2w"]) for v in views]
    if binary:
        with open(os.path.join(sparse, "cameras.bin"), "wb") as fh:
            fh.write(struct.pack("<QIiQQ4d", 1, 1, 1, w, h, f, f, 0.5 * w, 0.5 * h))
        with open(os.path.join(sparse, "images.bin"), "wb") as fh:
            fh.write(struct.pack("<Q", len(views)))
            for i, ((q, t), name) in enumerate(zip(poses, names)):
                fh.write(struct.pack("<I7dI", i + 1, *q, *t, 1))
                fh.write(name.encode() + b"\0")
                fh.write(struct.pack("<Q", 0))
        with open(os.path.join(sparse, "points3D.bin"), "wb") as fh:
            fh.write(struct.pack("<Q", 0))
    else:
        with open(os.path.join(sparse, "cameras.txt"), "w") as fh:
            fh.write("# CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n")
            fh.write(f"1 PINHOLE {w} {h} {f!r} {f!r} {0.5 * w!r} {0.5 * h!r}\n")
        with open(os.path.join(sparse, "images.txt"), "w") as fh:
            fh.write("# IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n# POINTS2D[]\n")
            for i, ((q, t), name) in enumerate(zip(poses, names)):
                fh.write(" ".join(repr(x) for x in [i + 1, *q, *t, 1]) + f" {name}\n\n")
        with open(os.path.join(sparse, "points3D.txt"), "w") as fh:
            fh.write("# POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[]\n")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("blender_dir")
    p.add_argument("out_dir")
    p.add_argument("--layout", required=True, choices=["nerfstudio", "colmap-text", "colmap-bin"])
    p.add_argument("--max-views", type=int, default=0, help="first N views of each split (0: all)")
    p.add_argument("--splits", default="train,test")
    a = p.parse_args()
    views, angle, size = read_views(a.blender_dir, a.splits.split(","), a.max_views)
    os.makedirs(a.out_dir, exist_ok=True)
    if a.layout == "nerfstudio":
        write_nerfstudio(a.out_dir, views, angle, size)
    else:
        write_colmap(a.out_dir, views, angle, size, a.layout == "colmap-bin")
    print(f"wrote {len(views)} views as {a.layout} to {a.out_dir}")


if __name__ == "__main__":
    main()
