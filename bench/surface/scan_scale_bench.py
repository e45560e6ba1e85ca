#!/usr/bin/env python3
"""Scan-scale surface reconstruction: vc3d-reconstruct against Open3D's screened Poisson on the
same oriented samples of a mesh, in one run. Prints one JSON object.

Inputs are made by vc3d-sample-mesh (seeded) from --mesh, so anyone can rebuild them. Every
method runs in its own process under /usr/bin/time (wall time and peak RSS); every output mesh is
measured against --mesh by vc3d-mesh-quality (area-uniform samples on each mesh, their exact
distances to the other mesh's triangles: Chamfer, Hausdorff, F-score as in vc3d-reconstruct's
metrics.json).

Usage: /usr/bin/python3 scan_scale_bench.py --bin build/bin --mesh bun_zipper.ply --work DIR
       [--sizes 1000000] [--resolutions 512] [--depths 10] [--threads 2] [--noisy]
       [--ranks 1,2] (vc3d under mpirun, when it was built with MPI)
       [--cgal] (also CGAL's Poisson through vc3d-reconstruct --method cgal-poisson, one process)
       [--variants sphere,polynomial,d2] (MLS fits: degree 1 with the sphere term, the plane, degree 2)
       [--noise 0,0.001,0.0025,0.005 --outliers 0,0.02,0.05] (a grid of noisy sets: Gaussian noise
        on positions as a fraction of the diagonal, jittered normals, uniform outliers)
       [--watertight] (score against a closed version of --mesh: Open3D's Poisson at depth 8 of
        its samples, made once in --work, so that hole-closing does not count against Poisson)
       [--result-dir DIR] (also DIR/result.json and DIR/command.txt: a run for vc3d-report --runs)
"""
import argparse
import json
import os
import re
import subprocess
import sys


def timed(cmd, env=None):
    """Runs cmd under /usr/bin/time; returns (wall seconds, peak RSS bytes, stderr text)."""
    proc = subprocess.run(["/usr/bin/time", "-f", "TIME %e %M"] + cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    m = re.findall(r"TIME ([0-9.]+) ([0-9]+)", proc.stderr)[-1]
    return float(m[0]), int(m[1]) * 1024, proc.stderr


def quality(bin_dir, mesh_path, ref_path, samples):
    """vc3d-mesh-quality: area-uniform samples, exact point-to-triangle distances both ways."""
    proc = subprocess.run([os.path.join(bin_dir, "vc3d-mesh-quality"), "--mesh", mesh_path, "--reference", ref_path,
                           "--samples", str(samples)], capture_output=True, text=True, check=True)
    q = json.loads(proc.stdout)
    return {k: q[k] for k in ("chamfer", "chamfer_rel_diagonal", "hausdorff", "hausdorff_rel_diagonal", "fscore",
                              "fscore_tau", "triangles")}


def open3d_worker(args):
    import open3d as o3d
    pcd = o3d.io.read_point_cloud(args.input)
    mesh, _ = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(pcd, depth=args.depth)
    o3d.io.write_triangle_mesh(args.output, mesh)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--bin", required=True)
    p.add_argument("--mesh", required=True)
    p.add_argument("--work", required=True)
    p.add_argument("--sizes", default="1000000")
    p.add_argument("--resolutions", default="512")
    p.add_argument("--depths", default="10")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--samples", type=int, default=200000)
    p.add_argument("--noisy", action="store_true", help="also the noisy set: 0.1%% noise, jittered normals, 1%% outliers")
    p.add_argument("--ranks", default="", help="comma-separated MPI rank counts for vc3d (e.g. 1,2)")
    p.add_argument("--cgal", action="store_true", help="also CGAL's Poisson (vc3d-reconstruct --method cgal-poisson)")
    p.add_argument("--variants", default="sphere", help="MLS fits: sphere, polynomial (the plane), d2")
    p.add_argument("--noise", default="", help="comma-separated noise levels (fractions of the diagonal)")
    p.add_argument("--outliers", default="0", help="comma-separated outlier fractions for --noise")
    p.add_argument("--watertight", action="store_true", help="score against a closed version of --mesh")
    p.add_argument("--result-dir", help="also write result.json and command.txt to this folder (a run vc3d-report reads)")
    p.add_argument("--open3d-worker", action="store_true")
    p.add_argument("--input")
    p.add_argument("--output")
    p.add_argument("--depth", type=int)
    args = p.parse_args()
    if args.open3d_worker:
        return open3d_worker(args)
    os.makedirs(args.work, exist_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS=str(args.threads))
    reference = args.mesh
    if args.watertight:
        reference = os.path.join(args.work, "reference_watertight.ply")
        if not os.path.exists(reference):
            seed_points = os.path.join(args.work, "reference_seed_samples.ply")
            subprocess.run([os.path.join(args.bin, "vc3d-sample-mesh"), "--input", args.mesh, "--points", "1000000",
                            "--seed", "3", "--output", seed_points], check=True, capture_output=True)
            timed([sys.executable, os.path.abspath(__file__), "--open3d-worker", "--input", seed_points,
                   "--output", reference, "--depth", "8", "--bin", "-", "--mesh", "-", "--work", "-"], env)
    # (points, noise, normal noise, outliers): the clean sizes, then the noisy grid at the first size.
    sets = [(int(n), 0.0, 0.0, 0.0) for n in args.sizes.split(",")]
    first = int(args.sizes.split(",")[0])
    if args.noisy:
        sets.append((first, 0.001, 0.1, 0.01))
    for level in [float(x) for x in args.noise.split(",") if x]:
        for outliers in [float(x) for x in args.outliers.split(",") if x]:
            if level > 0 or outliers > 0:
                sets.append((first, level, 0.1, outliers))
    fits = {"sphere": ["--degree", "1", "--basis", "sphere"], "polynomial": ["--degree", "1", "--basis", "polynomial"],
            "d2": ["--degree", "2"]}
    rows = []
    for n, level, normal_noise, outliers in sets:
        noisy = level > 0 or outliers > 0
        tag = f"{n}" + (f"_n{level:g}_o{outliers:g}" if noisy else "")
        path = os.path.join(args.work, f"samples_{tag}.ply")
        if not os.path.exists(path):
            extra = ["--noise", str(level), "--normal-noise", str(normal_noise), "--outliers", str(outliers)] if noisy else []
            subprocess.run([os.path.join(args.bin, "vc3d-sample-mesh"), "--input", reference, "--points", str(n),
                            "--seed", "7", "--output", path] + extra, check=True, capture_output=True)
        noise_fields = {"noise": level, "normal_noise": normal_noise, "outliers": outliers}
        for res in [int(r) for r in args.resolutions.split(",")]:
            for variant in args.variants.split(","):
                for ranks in ([int(r) for r in args.ranks.split(",")] if args.ranks else [0]):
                    out = os.path.join(args.work, f"vc3d_{tag}_{variant}_{res}_r{ranks}")
                    cmd = [os.path.join(args.bin, "vc3d-reconstruct"), "--input", path, "--resolution", str(res),
                           "--threads", str(args.threads), "--output-dir", out, "--overwrite",
                           "--set", "images.size=256"] + fits[variant]
                    if ranks:
                        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
                    wall, rss, _ = timed(cmd, env)
                    metrics = json.load(open(os.path.join(out, "metrics.json")))
                    row = {"method": f"vc3d-mls-{'d1-' + variant if variant != 'd2' else 'd2'}", "points": n,
                           "noisy": noisy, **noise_fields, "resolution": res, "wall_s": wall,
                           "peak_rss_mb": rss / 2**20, "threads": args.threads, "stages_s": metrics["time_s"],
                           "mls_points": metrics.get("mls_points"), "support_radius": metrics.get("support_radius"),
                           "ranks": metrics.get("ranks", 1)}
                    if "per_rank" in metrics:
                        row["per_rank"] = metrics["per_rank"]
                    row.update(quality(args.bin, os.path.join(out, "mesh.ply"), reference, args.samples))
                    rows.append(row)
                    print(json.dumps(row), file=sys.stderr)
        if args.cgal:
            out = os.path.join(args.work, f"cgal_{tag}")
            wall, rss, _ = timed([os.path.join(args.bin, "vc3d-reconstruct"), "--input", path, "--method", "cgal-poisson",
                                  "--threads", str(args.threads), "--output-dir", out, "--overwrite", "--set", "images.size=256"], env)
            row = {"method": "cgal-poisson", "points": n, "noisy": noisy, **noise_fields, "wall_s": wall,
                   "peak_rss_mb": rss / 2**20, "threads": args.threads}
            row.update(quality(args.bin, os.path.join(out, "mesh.ply"), reference, args.samples))
            rows.append(row)
            print(json.dumps(row), file=sys.stderr)
        for depth in [int(d) for d in args.depths.split(",") if d]:
            out = os.path.join(args.work, f"open3d_{tag}_d{depth}.ply")
            wall, rss, _ = timed([sys.executable, os.path.abspath(__file__), "--open3d-worker", "--input", path,
                                  "--output", out, "--depth", str(depth), "--bin", "-", "--mesh", "-", "--work", "-"], env)
            row = {"method": f"open3d-poisson-d{depth}", "points": n, "noisy": noisy, **noise_fields, "wall_s": wall,
                   "peak_rss_mb": rss / 2**20, "threads": args.threads}
            row.update(quality(args.bin, out, reference, args.samples))
            rows.append(row)
            print(json.dumps(row), file=sys.stderr)
    result = json.dumps({"benchmark": "scan_scale_surface", "mesh": args.mesh, "reference": reference,
                         "distance": "exact point-to-triangle (vc3d-mesh-quality)", "cores": os.cpu_count(),
                         "threads": args.threads, "rows": rows}, indent=2)
    print(result)
    if args.result_dir:
        os.makedirs(args.result_dir, exist_ok=True)
        with open(os.path.join(args.result_dir, "result.json"), "w") as f:
            f.write(result + "\n")
        with open(os.path.join(args.result_dir, "command.txt"), "w") as f:
            f.write("scan_scale_bench.py " + " ".join(sys.argv[1:]) + "\n")


if __name__ == "__main__":
    main()
