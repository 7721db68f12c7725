"""Benchmark of the Kossaczky bisection engine (Rust core, one core).

Builds and runs the `bench_bisect` example in release mode, each stage in its own process so
that peak memory (VmHWM) belongs to that stage only, with RAYON_NUM_THREADS=1:

- uniform: one Kuhn cube refined uniformly to >= 10 million leaves;
- local: one cube refined toward a sphere (centre 0.5, radius 0.3) to >= 3 million leaves,
  then coarsened back to the macro mesh.

Also times the same local refinement through the Python API at a smaller size.
Prints, as its last lines: uniform_tets_per_s, local_tets_per_s, bytes_per_leaf (peak RSS of
the uniform stage / leaves, forest included), coarsen_tets_per_s.

Usage: python benchmarks/bench_bisect.py [--uniform-leaves N] [--local-leaves N]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run_stage(mode: str, leaves: int) -> dict:
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "meccano-core", "--example", "bench_bisect", "--", mode, str(leaves)]
    out = subprocess.run(cmd, cwd=ROOT, env=env, check=True, capture_output=True, text=True).stdout
    figures = {}
    for line in out.splitlines():
        if "=" in line and ":" not in line:
            key, value = line.split("=", 1)
            figures[key] = float(value)
        else:
            print(line)
    return figures


def python_api_local(leaves: int) -> None:
    try:
        import numpy as np
        from meccano.bisection import Polycube
    except ImportError as e:  # extension not built: the Rust figures still stand
        print(f"python API: skipped ({e})")
        return
    f = Polycube([[0, 0, 0]])
    new = f.leaves()
    seconds = 0.0
    while f.n_leaves < leaves:
        mesh = f.leaf_mesh()
        rows = np.searchsorted(mesh.leaf_ids, new)
        p = mesh.points[mesh.tets[rows]]
        lo, hi = p.min(axis=1), p.max(axis=1)
        near = np.linalg.norm(np.clip(0.5, lo, hi) - 0.5, axis=1)
        far = np.linalg.norm(np.maximum(np.abs(lo - 0.5), np.abs(hi - 0.5)), axis=1)
        marked = new[(near <= 0.3) & (far >= 0.3)]
        if len(marked) == 0:
            break
        t = time.perf_counter()
        new = f.refine(marked)
        seconds += time.perf_counter() - t
    print(f"python API: local refinement to {f.n_leaves} leaves, {f.n_leaves / seconds:.0f} new leaves/s in refine calls")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uniform-leaves", type=int, default=10_000_000)
    ap.add_argument("--local-leaves", type=int, default=3_000_000)
    ap.add_argument("--python-leaves", type=int, default=300_000)
    args = ap.parse_args()
    u = run_stage("uniform", args.uniform_leaves)
    loc = run_stage("local", args.local_leaves)
    python_api_local(args.python_leaves)
    sys.stdout.flush()
    print(f"uniform_tets_per_s={u['uniform_tets_per_s']:.0f}")
    print(f"local_tets_per_s={loc['local_tets_per_s']:.0f}")
    print(f"bytes_per_leaf={u['bytes_per_leaf']:.1f}")
    print(f"coarsen_tets_per_s={loc['coarsen_tets_per_s']:.0f}")


if __name__ == "__main__":
    main()
