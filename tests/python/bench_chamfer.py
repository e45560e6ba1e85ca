"""Cost of calling vc3d.chamfer_distance from Python against the same C++ call (run by hand).

Both sides run the loop of bench/points' `op` on the same float32 clouds in the same process:
fresh leaf copies of x and y, forward, sum, backward. The C++ side is vc3d._core._time_chamfer_cpp
(the loop timed in C++); the Python side is the loop written in Python. Rounds alternate between
the two; the best and the median of each are reported, and their ratio. A last case times the
fixed cost of one call (clouds of 8 points, 2000 calls per side): what Python adds to a call
whatever its size, robust to the noise of a busy machine. Prints JSON.

    PYTHONPATH=build/python /usr/bin/python3 tests/python/bench_chamfer.py [--threads N] [--reps R]
"""

import argparse
import json
import os
import statistics
import time

import torch

import vc3d
from vc3d import _core


def python_call(x0, y0):
    start = time.perf_counter()
    x = x0.detach().clone().requires_grad_(True)
    y = y0.detach().clone().requires_grad_(True)
    vc3d.chamfer_distance(x, y).sum().backward()
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=os.cpu_count())
    parser.add_argument("--reps", type=int, default=0, help="rounds per case (0: 21 at 8 x 4k, 5 at 10^6)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    for b, n in [(8, 4000), (1, 1000000)]:
        g = torch.Generator().manual_seed(0)
        x = torch.rand(b, n, 3, generator=g)
        y = torch.rand(b, n, 3, generator=g)
        reps = args.reps or (21 if n < 100000 else 5)
        python_call(x, y), _core._time_chamfer_cpp(x, y, True, "auto", 1)  # warm-up
        py, cpp = [], []
        for _ in range(reps):
            py.append(python_call(x, y))
            cpp.append(_core._time_chamfer_cpp(x, y, True, "auto", 1)[0])
        rows.append({"B": b, "N": n, "M": n, "repetitions": reps,
                     "python_best_s": min(py), "cpp_best_s": min(cpp),
                     "python_median_s": statistics.median(py), "cpp_median_s": statistics.median(cpp),
                     "ratio_best": min(py) / min(cpp),
                     "ratio_median": statistics.median(py) / statistics.median(cpp)})
    g = torch.Generator().manual_seed(0)
    x, y = torch.rand(1, 8, 3, generator=g), torch.rand(1, 8, 3, generator=g)
    calls = 2000
    py = statistics.median(python_call(x, y) for _ in range(calls))
    cpp = statistics.median(_core._time_chamfer_cpp(x, y, True, "auto", calls))
    overhead = {"B": 1, "N": 8, "calls": calls, "python_median_us": py * 1e6, "cpp_median_us": cpp * 1e6,
                "python_extra_us": (py - cpp) * 1e6}
    for row in rows:  # the fixed extra cost relative to each case's C++ time
        row["fixed_extra_relative_to_cpp_best"] = (py - cpp) / row["cpp_best_s"]
    print(json.dumps({"threads": torch.get_num_threads(), "dtype": "float32", "torch": torch.__version__,
                      "vc3d": vc3d.__version__, "cases": rows, "per_call_overhead": overhead}, indent=2))


if __name__ == "__main__":
    main()
