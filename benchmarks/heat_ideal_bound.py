"""The a-priori bound on what adaptivity can gain on the manufactured problem (issue 14, target
spacetime_dofs_vs_uniform): u = sin(pi t) g(x), g = exp(-10 |x|^2) on [-1, 1]^3, t in [0, 1],
P1 elements and backward Euler, the error max_n ||u(t_n) - U^n|| (the benchmark's).

Model (equidistribution with local errors):
- space: the L2 error of P1 on a mesh of size h(x) is c ||h^2 D^2 u||; at a given error the mesh
  of fewest nodes has h ~ |D^2 u|^(-2/7), and its node count over the uniform mesh's at the same
  error is R_s = (int w^(6/7))^(7/4) / (|Omega| (int w^2)^(3/4)), w = |D^2 g| (Frobenius);
  in time the space error must hold at every t: the ideal mesh at t has R_s sin(pi t)^(3/2) of
  the nodes of the uniform mesh at u's peak;
- time: backward Euler's error at the time nodes, measured on a fixed mesh against tau / 64:
  kt tau p(t) (p its profile, max 1); the ideal step is tau(t) = e_time / (kt p(t));
- the error split e_space + e_time = eps is optimised, for the ideal run and for the best uniform
  run (fixed h, fixed tau); the benchmark's own uniform family (6, 12, 24 cubes, tau / 4 per
  level) is what spacetime_dofs_vs_uniform divides by.
Measured constants (this script measures them): the space error at u's peak on 12 cubes, cs;
kt and p(t) on 12 cubes. No granularity (h halves per mark of 3 bisections, tau moves by sqrt 2)
and no initial mesh beyond a floor of 125 nodes: a lower bound on any such adaptive run.

Usage: python benchmarks/heat_ideal_bound.py [--steps DIR/box_steps.json]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def space_ratio(n=400):
    s = (np.arange(n) + 0.5) / n * 2 - 1
    x, y, z = np.meshgrid(s, s, s, indexing="ij", sparse=True)
    r2 = x * x + y * y + z * z
    # D^2 g = g (-20 I + 400 x x^T): eigenvalues -20 (twice) and 400 r^2 - 20.
    w = np.exp(-10 * r2) * np.sqrt(2 * 400 + (400 * r2 - 20) ** 2)
    dv = (2 / n) ** 3
    return (w ** (6 / 7)).sum() * dv, (w ** 2).sum() * dv


def measured_constants(n=12):
    from bench_heat import FixedMesh
    from meccano import fem
    from meccano.heat import Frame, HeatOptions, Manufactured, run_heat

    m = FixedMesh([-1.0] * 3, [1.0] * 3, n)
    _, M = fem.assemble(m.points, m.tets, 1.0)
    times = tuple(k / 8 for k in range(1, 9))

    def run(tau):
        out = {}
        o = HeatOptions(t_end=1.0, tau0=tau, tau_min=tau / 10, tau_max=tau, adapt=False, tol=1e9, snapshot_times=times[:-1])
        r = run_heat(m, Manufactured(), Frame(np.zeros(3), 1.0), o,
                     on_snapshot=lambda t, p, tt, u, *a: out.__setitem__(round(t, 9), u.copy()))
        return out, r

    ref, rr = run(1 / 512)
    cs = max(s["error_l2"] for s in rr.steps)  # tau / 512: the space error alone
    kts = []
    for tau in (1 / 16, 1 / 32):
        snap, _ = run(tau)
        e = np.array([np.sqrt((snap[t] - ref[t]) @ (M @ (snap[t] - ref[t]))) for t in sorted(ref) if t > 0])
        kts.append(e / tau)
    prof = kts[-1]
    return cs, float(prof.max()), np.concatenate([[0.0], prof / prof.max()]), n


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", help="an adaptive run's box_steps.json (bench_heat --out DIR) to compare with")
    a = ap.parse_args(argv)
    i67, i2 = space_ratio()
    rs = i67 ** 1.75 / (8.0 * i2 ** 0.75)
    print(f"space alone: R_s = {rs:.4f} (int w^(6/7) = {i67:.4g}, int w^2 = {i2:.4g}, |Omega| = 8)")
    cs, kt, prof, n0 = measured_constants()
    print(f"measured on {n0} cubes: space error at the peak {cs:.4g} (h^2); time error at the nodes {kt:.4g} tau, "
          f"profile at t = k/8: {np.round(prof, 3).tolist()}")
    t = (np.arange(4000) + 0.5) / 4000
    S, p = np.sin(np.pi * t), np.interp(t, np.linspace(0, 1, len(prof)), prof)

    def nodes(e):
        return (n0 * np.sqrt(cs / e) + 1) ** 3

    def ideal(eps):
        best = None
        for x in np.linspace(0.05, 0.95, 181):
            na = np.maximum(rs * S ** 1.5 * nodes(x * eps), 125)
            tau = np.minimum((1 - x) * eps / (kt * np.maximum(p, 1e-3)), 0.1)
            c = (na / tau).mean()
            if best is None or c < best[0]:
                best = (c, x, float((1 / tau).mean()), float(na.max()), float(na.mean()))
        return best

    def best_uniform(eps):
        return min((nodes(x * eps) * kt / ((1 - x) * eps), x) for x in np.linspace(0.05, 0.95, 181))

    uni = [(0.09893, 686), (0.03696, 17576), (0.01038, 500000)]  # the benchmark's family, t in [0, 1]
    le, ls = np.log([u[0] for u in uni]), np.log([u[1] for u in uni])
    slope = (ls[2] - ls[1]) / (le[2] - le[1])
    errs = [0.02, 0.0085, 0.004]
    run = None
    if a.steps:
        run = json.loads(Path(a.steps).read_text())
        errs = sorted(set(errs + [max(s["error_l2"] for s in run)]), reverse=True)
    for eps in errs:
        c, x, steps, nmax, nmean = ideal(eps)
        cu, xu = best_uniform(eps)
        fam = float(np.exp(ls[2] + slope * (np.log(eps) - le[2])))
        print(f"error {eps:.4g}: ideal adaptive {c:.4g} space-time dofs ({steps:.1f} steps, nodes max {nmax:.0f} mean "
              f"{nmean:.0f}, space share {x:.2f}); best uniform {cu:.4g} (space share {xu:.2f}); the benchmark's "
              f"uniform {fam:.4g}: ideal / benchmark's uniform = {c / fam:.4f}, ideal / best uniform = {c / cu:.4f}")
    if run:
        st = sum(s["nodes"] for s in run)
        nodes_run = [s["nodes"] for s in run]
        print(f"the run: {st} space-time dofs, {len(run)} steps, nodes max {max(nodes_run)} mean {np.mean(nodes_run):.0f}, "
              f"error {max(s['error_l2'] for s in run):.4g}")


if __name__ == "__main__":
    sys.exit(main())
