"""Benchmark of the adaptive heat solver (issue 14): the paper's Section 4 run and the
manufactured problem.

1. Assembly: stiffness + mass of a 105k-tetrahedron Kuhn box, median of 5 (us per tet).
2. Manufactured problem u = sin(pi t) exp(-10 |x|^2) (ALBERTA's/AMDiS's heat demo):
   - orders on uniform meshes of the unit box (6, 12, 24 cubes a side, tau / 4 per level, the
     L-infinity(L2) and L-infinity(H1) errors; the slope between the two finest);
   - an adaptive run on AdaptiveMesh.box([-1]^3, [1]^3, 6) for t in [0, T] (T = 1 unless
     --box-t-end: u's whole hump, from 0 back to 0), tol 0.01 and the space constant derived
     from the steady sines (--box-tol, --box-space-constant; 1 is AMDiS's): the effectivity
     max_k eta / max_k error over the run, and its space-time degrees of freedom (sum over
     steps of the nodes) against uniform runs of [-1, 1]^3 at equal L-infinity(L2) error
     (the uniform error is interpolated, or extrapolated with the measured order, in log-log).
3. The bunny (data/surfaces/stanford-bunny.obj, holes filled, ~55k tets) with the Gaussian
   source moving on a circle inside the solid, t in [0, 4]: `meccano heat` as a user runs it.

Prints, as its last lines: heat_s, steps, solve_s_per_step, adapt_s_per_step,
assemble_us_per_tet, min_q1_initial, min_q1_run, mean_q1_min, dofs_max, dofs_final, l2_rate,
h1_rate, effectivity_min, effectivity_max, spacetime_dofs_vs_uniform.

Usage: python benchmarks/bench_heat.py [--out DIR] [--tol T] [--box-t-end T] [--box-tol T] [--box-space-constant C]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def kuhn_box(lo, hi, n):
    """The Kuhn mesh of the box [lo, hi], n cubes a side: (points, tets, boundary flags)."""
    from meccano.testing import kuhn_grid

    g, t = kuhn_grid(n)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    k = np.rint(g * n)
    return lo + (hi - lo) * g, t, ((k == 0) | (k == n)).any(axis=1)


class FixedMesh:
    """A mesh that does not adapt (uniform runs)."""

    def __init__(self, lo, hi, n):
        self.points, self.tets, self.boundary = kuhn_box(lo, hi, n)
        self.level = np.zeros(len(self.tets), dtype=np.int64)


def bench_assembly() -> float:
    from meccano import fem

    p, t, _ = kuhn_box([0, 0, 0], [1, 1, 1], 26)
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        fem.assemble(p, t, 1.0)
        times.append(time.perf_counter() - t0)
    us = float(np.median(times)) / len(t) * 1e6
    print(f"assembly: {len(t)} tets, stiffness + mass CSR, median of 5: {us:.3f} us/tet")
    return us


def uniform_runs(ns, T, lo, hi, unit):
    from meccano.heat import Frame, HeatOptions, Manufactured, run_heat

    rows = []
    for i, n in enumerate(ns):
        m = FixedMesh([lo] * 3, [hi] * 3, n)
        tau = T / 2 / 4 ** i
        o = HeatOptions(t_end=T, tau0=tau, tau_min=tau / 10, tau_max=tau, adapt=False, tol=1e9)
        t0 = time.perf_counter()
        run = run_heat(m, Manufactured(), Frame(np.zeros(3), unit) if unit else Frame.of(m.points), o)
        e2 = max(s["error_l2"] for s in run.steps)
        e1 = max(s["error_h1"] for s in run.steps)
        st = sum(s["nodes"] for s in run.steps)
        rows.append((n, len(m.tets), len(run.steps), e2, e1, st, max(s["error_l2_interval"] for s in run.steps)))
        print(f"uniform n={n}: {len(m.tets)} tets, {len(run.steps)} steps, Linf(L2) {e2:.4g}, Linf(H1) {e1:.4g}, "
              f"space-time dofs {st}, {time.perf_counter() - t0:.1f} s", flush=True)
    return rows


def bench_manufactured(box_t_end, box_tol, box_c, out):
    import meccano
    from meccano.cli.heat import effectivity
    from meccano.heat import Frame, HeatOptions, Manufactured, run_heat

    rows = uniform_runs((6, 12, 24), 0.25, -0.5, 0.5, 1.0)
    e = np.array([(r[3], r[4]) for r in rows])
    rates = np.log2(e[:-1] / e[1:])
    print(f"orders (unit box, h/2 and tau/4 per level): L2 {rates[:, 0].round(3).tolist()}, "
          f"H1 {rates[:, 1].round(3).tolist()}")
    m = meccano.AdaptiveMesh.box([-1.0] * 3, [1.0] * 3, 6)
    t0 = time.perf_counter()
    run = run_heat(m, Manufactured(), Frame.of(m.points), HeatOptions(t_end=box_t_end, tol=box_tol, c0=box_c, c1=box_c))
    eff = effectivity(run.steps)
    err = max(s["error_l2"] for s in run.steps)
    st_adapt = sum(s["nodes"] for s in run.steps)
    tets = [s["tets"] for s in run.steps]
    print(f"adaptive box: t in [0, {box_t_end:g}], tol {box_tol:g}, C0 = C1 = {box_c:.4g}: {len(run.steps)} steps, tets "
          f"{min(tets)}..{max(tets)}, Linf(L2) error {err:.4g}, effectivity {eff.min():.3g}..{eff.max():.3g}, "
          f"space-time dofs {st_adapt}, {time.perf_counter() - t0:.1f} s", flush=True)
    uni = uniform_runs((6, 12, 24), box_t_end, -1.0, 1.0, None)
    le = np.log([r[3] for r in uni])
    ls = np.log([r[5] for r in uni])
    # log(space-time dofs) against log(error), through the two finest runs (interpolation when
    # the adaptive error lies between them, extrapolation with the measured slope beyond).
    slope = (ls[2] - ls[1]) / (le[2] - le[1])
    st_uniform = float(np.exp(ls[2] + slope * (np.log(err) - le[2])))
    ratio = st_adapt / st_uniform
    how = "interpolated" if uni[2][3] <= err <= uni[1][3] else "extrapolated"
    print(f"uniform space-time dofs at error {err:.4g}: {st_uniform:.4g} ({how}, slope {slope:.3f}); "
          f"adaptive / uniform = {ratio:.3g}")
    # The same comparison in the norm the estimate bounds (the dG(0) solution's error over
    # whole steps), for information: the target's norm is the one above.
    err_i = max(s["error_l2_interval"] for s in run.steps)
    li = np.log([r[6] for r in uni])
    slope_i = (ls[2] - ls[1]) / (li[2] - li[1])
    st_uniform_i = float(np.exp(ls[2] + slope_i * (np.log(err_i) - li[2])))
    print(f"in the dG(0) L-infinity(L2) norm (over whole steps): adaptive error {err_i:.4g}, uniform space-time dofs "
          f"there {st_uniform_i:.4g}; adaptive / uniform = {st_adapt / st_uniform_i:.3g}")
    if out:
        (Path(out) / "box_steps.json").write_text(json.dumps(run.steps))
    return rates[-1], eff, ratio


def bench_bunny(out, tol):
    from meccano.cli import main

    out = Path(out) / "bunny"
    t0 = time.perf_counter()
    code = main(["heat", str(ROOT / "data/surfaces/stanford-bunny.obj"), "--fill-holes", "--out", str(out),
                 "--tol", str(tol), "--quiet"])
    wall = time.perf_counter() - t0
    if code != 0:
        print(f"bunny run failed (exit {code})")
        return None
    rep = json.loads((out / "report.json").read_text())
    sm = rep["summary"]
    tets = [s["tets"] for s in rep["steps"]]
    t = np.array([s["t"] for s in rep["steps"]])
    # Coarsening: tets at each time after the first revolution against one revolution earlier.
    period = 2 * np.pi / rep["problem"]["omega"]
    ratios = [tets[i] / tets[int(np.searchsorted(t, ti - period))] for i, ti in enumerate(t) if ti >= period]
    print(f"bunny: mesh {sm['mesh_s']:.1f} s, heat {sm['heat_s']:.1f} s (wall {wall:.1f} s), {sm['steps']} steps, "
          f"tets {sm['tets_initial']} -> max {sm['tets_max']} -> {sm['tets_final']}; tets(t)/tets(t - revolution) "
          f"{min(ratios):.3g}..{max(ratios):.3g}" if ratios else "")
    return sm


def main_(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="/tmp/bench_heat")
    ap.add_argument("--tol", type=float, default=None, help="bunny tolerance (default: the command's)")
    # The whole life of the manufactured u = sin(pi t) g(x): from 0 back to 0 (the space error
    # dominates while u grows, the time error near t = 1, where u_t is largest).
    ap.add_argument("--box-t-end", type=float, default=1.0)
    # The space constant derived from the steady sines (heat/estimator.py), and the tolerance
    # that with it gives the accuracy the AMDiS constant C0 = C1 = 1 gave at tol 0.05 (L-infinity
    # (L2) error 0.0084 against 0.0085).
    from meccano.heat.estimator import KUHN_SPACE_CONSTANT

    ap.add_argument("--box-tol", type=float, default=0.01)
    ap.add_argument("--box-space-constant", type=float, default=KUHN_SPACE_CONSTANT,
                    help="C0 = C1 of the box run (1: AMDiS's)")
    ap.add_argument("--skip-bunny", action="store_true")
    a = ap.parse_args(argv)
    Path(a.out).mkdir(parents=True, exist_ok=True)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        us = bench_assembly()
        rate, eff, ratio = bench_manufactured(a.box_t_end, a.box_tol, a.box_space_constant, a.out)
    from meccano.heat.adapt import HeatOptions

    sm = None if a.skip_bunny else bench_bunny(a.out, a.tol if a.tol is not None else HeatOptions().tol)
    nan = float("nan")
    g = (lambda k: sm[k]) if sm else (lambda k: nan)
    print(f"heat_s={g('heat_s'):.2f}")
    print(f"steps={g('steps')}")
    print(f"solve_s_per_step={g('solve_s_per_step'):.4f}")
    print(f"adapt_s_per_step={g('adapt_s_per_step'):.4f}")
    print(f"assemble_us_per_tet={us:.3f}")
    print(f"min_q1_initial={g('min_q1_initial'):.4f}")
    print(f"min_q1_run={g('min_q1_run'):.4f}")
    print(f"mean_q1_min={g('mean_q1_min'):.4f}")
    print(f"dofs_max={g('dofs_max')}")
    print(f"dofs_final={g('dofs_final')}")
    print(f"l2_rate={rate[0]:.3f}")
    print(f"h1_rate={rate[1]:.3f}")
    print(f"effectivity_min={eff.min():.3f}")
    print(f"effectivity_max={eff.max():.3f}")
    print(f"spacetime_dofs_vs_uniform={ratio:.4f}")


if __name__ == "__main__":
    sys.exit(main_())
