"""Time `meccano quality` (the whole command: start-up, reading, measuring) on a ~1M-tetrahedron mesh.

Usage: python benchmarks/bench_quality.py [--runs 5]
Prints per-run wall times and, as the last line, quality_s=<median seconds>.
"""
import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from meccano.io import write_tet_mesh
from meccano.testing import kuhn_grid


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--n", type=int, default=56, help="grid cubes per side (6 n^3 tetrahedra)")
    a = ap.parse_args()
    pts, tets = kuhn_grid(a.n)
    # Perturb inner nodes so the metrics have real work (and some elements invert).
    rng = np.random.default_rng(0)
    inner = np.all((pts > 0) & (pts < 1), axis=1)
    pts[inner] += rng.normal(scale=0.15 / a.n, size=(inner.sum(), 3))
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "grid.vtu"
        write_tet_mesh(path, pts, tets)
        times = []
        for _ in range(a.runs):
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "meccano", "quality", str(path), "--json"], check=True, capture_output=True)
            times.append(time.perf_counter() - t)
    print(f"tets={len(tets)} runs=" + " ".join(f"{t:.3f}" for t in times))
    print(f"quality_s={statistics.median(times):.3f}")


if __name__ == "__main__":
    main()
