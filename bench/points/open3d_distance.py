"""Open3D peer for bench/points: times PointCloud.compute_point_cloud_distance both ways.

Usage: /usr/bin/python3 open3d_distance.py X.bin Y.bin B N M REPS
X.bin, Y.bin: float32 (B, N, 3) and (B, M, 3) raw little-endian. Prints one JSON line:
{"seconds": best time for both directions over all B items, "chamfer": [per-item squared CD]}.
Open3D gives Euclidean nearest distances (forward only, no gradient).
"""
import json
import sys
import time

import numpy as np
import open3d as o3d


def main():
    xf, yf, b, n, m, reps = sys.argv[1], sys.argv[2], *map(int, sys.argv[3:7])
    x = np.fromfile(xf, dtype=np.float32).reshape(b, n, 3).astype(np.float64)
    y = np.fromfile(yf, dtype=np.float32).reshape(b, m, 3).astype(np.float64)
    clouds = [(o3d.geometry.PointCloud(o3d.utility.Vector3dVector(x[i])),
               o3d.geometry.PointCloud(o3d.utility.Vector3dVector(y[i]))) for i in range(b)]
    best, cd = float("inf"), []
    for _ in range(reps):
        t = time.perf_counter()
        cd = []
        for px, py in clouds:
            dx = np.asarray(px.compute_point_cloud_distance(py))
            dy = np.asarray(py.compute_point_cloud_distance(px))
            cd.append(float((dx ** 2).mean() + (dy ** 2).mean()))
        best = min(best, time.perf_counter() - t)
    print(json.dumps({"seconds": best, "chamfer": cd, "version": o3d.__version__}))


if __name__ == "__main__":
    main()
