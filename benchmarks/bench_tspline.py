"""Benchmark of `meccano tspline` (issue 15): the T-spline of the bunny's ~55k-element meccano
mesh and of nefertiti's default mesh. Meshes with `meccano mesh`, runs the T-spline in this
process, prints a table per model and, last, the bunny's key=value lines.

usage: python benchmarks/bench_tspline.py [--workdir DIR] [--fit interpolate|least-squares|faired]
                                         [--quality-target SJ] [--quality-steps N]

Each model runs with every fit; the last lines are the bunny's with --fit (default interpolate)
and the default quality optimisation (what `meccano tspline MESH` does; --quality-target 0: off).
The other fits run without the quality optimisation, for comparison.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time

import numpy as np
from pathlib import Path

DATA = Path(__file__).resolve().parent.parent / "data" / "surfaces"
MODELS = {
    "bunny": ("stanford-bunny.obj", ["--fill-holes", "--eps-rel", "3e-8"]),
    "nefertiti": ("nefertiti.obj", []),
}


def mesh(name, workdir):
    surf, opts = MODELS[name]
    out = Path(workdir) / f"{name}.vtu"
    subprocess.run([sys.executable, "-m", "meccano", "mesh", str(DATA / surf), "-o", str(out), "--quiet", *opts],
                   check=True, capture_output=True)
    return out


def volume_map_sj_below(path, res, bound=0.5):
    """The scaled Jacobian of the piecewise-linear volume map phi itself (per parametric
    tetrahedron, columns d phi / d u, v, w) at the Bezier elements' centres: the percentage below
    `bound`, the figure a spline that follows phi closely inherits."""
    import meshio
    from scipy.spatial import cKDTree

    m = meshio.read(path)
    T, X, U = m.cells_dict["tetra"], m.points, np.asarray(m.point_data["parametric"], float)
    Du = np.stack([U[T[:, k]] - U[T[:, 0]] for k in (1, 2, 3)], -1)
    J = np.stack([X[T[:, k]] - X[T[:, 0]] for k in (1, 2, 3)], -1) @ np.linalg.inv(Du)
    sj = np.linalg.det(J) / np.prod(np.linalg.norm(J, axis=1), 1)
    pb = res.param_box
    c = 0.5 * (pb[:, :3] + pb[:, 3:])
    inv = np.linalg.inv(Du)
    _, cand = cKDTree(U[T].mean(1)).query(c, k=32)
    found = np.full(len(c), -1)
    for j in range(cand.shape[1]):
        t = cand[:, j]
        lam = np.einsum("nij,nj->ni", inv[t], c - U[T[t, 0]])
        ok = (np.minimum(lam.min(1), 1 - lam.sum(1)) > -1e-9) & (found < 0)
        found[ok] = t[ok]
    s = sj[found[found >= 0]]
    return 100.0 * float((s < bound).mean())


def table(name, fit, tets, rep, wall):
    print(f"{name} (--fit {fit}): {tets} tetrahedra -> {rep['cells']} cells, {rep['bezier_elements']} Bezier elements, "
          f"{rep['control_points']} control points; {wall:.2f} s")
    print(f"  scaled Jacobian centre min {rep['min_scaled_jacobian_centre']:.4f} mean {rep['mean_scaled_jacobian_centre']:.4f}, "
          f"Gauss min {rep['min_scaled_jacobian_gauss']:.4f}; {rep['pct_sj_below_0.5']:.2f}% below 0.5")
    print(f"  negative elements {rep['negative_cells_before_repair']} -> {rep['negative_cells_after_refinement']} "
          f"(refinement) -> {rep['negative_cells']} (optimisation)")
    lam = f"; fairing weight {rep['fairing']:.3g}" if fit.startswith("faired") else ""
    if "quality" in rep:
        qr = rep["quality"]
        lam += (f"; quality optimisation: {qr['steps']} steps, elements below 0.5 {qr['below_before']} -> {qr['below_after']}, "
                f"{qr['moved']} control points moved")
    print(f"  fit max {rep['fit_max_rel']:.5f} rms {rep['fit_rms_rel']:.6f} of the diagonal{lam}")
    print("  times " + ", ".join(f"{k} {v:.2f}" for k, v in rep["times"].items()))


def main():
    import meshio
    import meccano
    from meccano.tspline import FITS, QUALITY_STEPS, QUALITY_TARGET

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--workdir", default=None)
    ap.add_argument("--fit", choices=FITS, default="interpolate", help="the fit whose bunny figures end the output")
    ap.add_argument("--quality-target", type=float, default=QUALITY_TARGET,
                    help=f"the quality optimisation's centre scaled Jacobian target for the last fit of each model "
                         f"(default {QUALITY_TARGET:g}, the library's; 0: off)")
    ap.add_argument("--quality-steps", type=int, default=QUALITY_STEPS,
                    help=f"its Gauss-Newton steps at most (default {QUALITY_STEPS})")
    args = ap.parse_args()
    workdir = args.workdir or tempfile.mkdtemp(prefix="bench_tspline_")
    reps = {}
    for name in ("nefertiti", "bunny"):
        path = mesh(name, workdir)
        tets = len(meshio.read(path).cells[0].data)
        # The other fits first, so the chosen one's figures end the output.
        for fit in [f for f in FITS if f != args.fit] + [args.fit]:
            t = time.perf_counter()
            q = args.quality_target if fit == args.fit else 0.0
            res = meccano.tspline(path, fit=fit, quality_target=q, quality_steps=args.quality_steps)
            wall = time.perf_counter() - t
            rep = res.report
            reps[name] = (rep, wall)
            table(name, fit + (f", --quality-target {q:g}" if q else ", --quality-target 0"), tets, rep, wall)
        print(f"  the volume map phi itself: {volume_map_sj_below(path, res):.2f}% of the element centres have scaled Jacobian below 0.5")
    print(f"bunny, --fit {args.fit}, --quality-target {args.quality_target:g}, --quality-steps {args.quality_steps}:")
    print(f"tspline_s={rep['times']['tspline']:.3f}")
    print(f"cells={rep['bezier_elements']}")
    print(f"control_points={rep['control_points']}")
    print(f"min_scaled_jacobian={rep['min_scaled_jacobian_gauss']:.4f}")
    print(f"pct_sj_below_0.5={rep['pct_sj_below_0.5']:.3f}")
    print(f"negative_cells={rep['negative_cells']}")
    print(f"fit_max_rel={rep['fit_max_rel']:.5f}")
    print(f"fit_rms_rel={rep['fit_rms_rel']:.6f}")


if __name__ == "__main__":
    main()
