"""Surface reconstruction in ten lines: an oriented point cloud PLY in, a triangle mesh PLY out.

Run:  PYTHONPATH=build/python /usr/bin/python3 examples/python/reconstruct_ply.py \
          data/bunny/bunny_3dvc_hw2_normals.ply /tmp/bunny_mesh.ply [--degree 1] [--resolution 128]
"""

import argparse

import vc3d

parser = argparse.ArgumentParser(description="MLS surface reconstruction of a PLY point cloud")
parser.add_argument("input")
parser.add_argument("output")
parser.add_argument("--degree", type=int, default=1)
parser.add_argument("--resolution", type=int, default=128)
args = parser.parse_args()

cloud = vc3d.read_ply(args.input)  # {'points': (N, 3), 'normals': (N, 3)} NumPy arrays
vertices, faces = vc3d.reconstruct(cloud["points"], cloud.get("normals"), degree=args.degree,
                                   resolution=args.resolution)
vc3d.write_ply(args.output, vertices, faces=faces)
print(f"{len(cloud['points'])} points -> {len(vertices)} vertices, {len(faces)} triangles -> {args.output}")
