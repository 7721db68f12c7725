"""Benchmark of `meccano mesh` against TetGen on the same inputs, in the same run.

nefertiti at three tolerances (aimed at the paper's Table 1 sizes, about 200k, 470k and 650k
tetrahedra) and the Stanford bunny closed by hole filling (about 55k); TetGen (PyPI ``tetgen``,
``-pq1.2Y``: keep the surface, quality switch on) on the same surfaces. Prints the Table 1
layout for each and, as the last lines, the figures of the middle nefertiti size:
meccano_s, tetgen_s, time_ratio (meccano / TetGen), min_q1, mean_q1, inverted, hausdorff_rel,
peak_bytes_per_tet, param_s (the cube map of nefertiti in that run) and tets_per_s (tetrahedra over
meccano_s);
then every surface in data/surfaces/ at the default tolerance (``--fill-holes`` where the surface
needs it; refused surfaces are listed and left out) and default_hausdorff_rel_max (the largest
sampled two-sided Hausdorff distance over them), default_bound_rel_max (the largest bound the
mesher measured), default_min_q1 and default_mean_q1 (the worst over them).
With ``--max-error-rel R`` the survey runs every surface at that length tolerance instead of the
default (``meccano mesh --max-error-rel R``) and its lines are named survey_* after a line
survey_max_error_rel=R; the Table 1 runs keep their --eps-rel.

Targets (printed, not asserted): inverted = 0, min q1 >= 0.3, mean q1 >= 0.78,
time_ratio <= 0.5, peak memory < 1 KB per tetrahedron, hausdorff_rel < 0.5% at the middle size,
param_s <= 1, tets_per_s >= 150k.

Usage: python benchmarks/bench_mesh.py [--eps-rel R1 R2 R3] [--bunny-eps-rel R] [--default-only] [--max-error-rel R]
[--polish-sweeps N] (every meccano run polished, `meccano mesh --polish-sweeps N`)
Each meccano run is a fresh process (`meccano mesh --report`), so peak memory is its own.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import meccano
from meccano.report import format_quality_table

ROOT = Path(__file__).resolve().parent.parent
# `meccano mesh` options every meccano run of this script takes (--polish-sweeps N).
POLISH: list[str] = []
DATA = ROOT / "data" / "surfaces"


def run_meccano(surface, eps_rel, extra=()):
    """`meccano mesh` in a fresh process at eps_rel (None: the default tolerance)."""
    with tempfile.TemporaryDirectory() as d:
        rep = Path(d) / "r.json"
        tol = [] if eps_rel is None else ["--eps-rel", str(eps_rel)]
        cmd = [sys.executable, "-m", "meccano", "mesh", str(surface), "-o", str(Path(d) / "m.vtu"),
               *tol, "--report", str(rep), "--quiet", *extra, *POLISH]
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if r.returncode != 0:
            # A failed size is a result too: printed, and the others still run.
            return {"failed": r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit {r.returncode}"}, wall
        return json.loads(rep.read_text()), wall


def run_tetgen(surface, fill_holes=False, switches="pq1.2Y"):
    import tetgen

    surf = meccano.read_surface(surface, fill_holes=fill_holes)
    t0 = time.perf_counter()
    nodes, elems = tetgen.TetGen(surf.vertices, surf.faces.astype(np.int32)).tetrahedralize(switches=switches + "Q")[:2]
    s = time.perf_counter() - t0
    nodes, elems = np.asarray(nodes, float), np.asarray(elems, np.int64)
    rep = meccano.quality_report(nodes, elems)
    if rep["orientation_flipped"]:
        elems = elems[:, [0, 2, 1, 3]]
        rep = meccano.quality_report(nodes, elems, auto_orient=False)
    return rep, s


def show(title, rep):
    if "failed" in rep:
        print(f"{title}: FAILED: {rep['failed']}\n")
        return
    print(format_quality_table(rep, title=title))
    if "times" in rep:
        print("  stage times (s): " + ", ".join(f"{k} {v:.2f}" for k, v in rep["times"].items()))
        print(f"  peak memory {rep['peak_memory_bytes'] / rep['tets']:.0f} B/tet, "
              f"hausdorff {rep['hausdorff_abs']:.4g} ({100 * rep['hausdorff_rel']:.3f}% of the diagonal), "
              f"bound {100 * rep['hausdorff_bound_rel']:.3f}%")
    print()


def default_survey(max_error_rel=None):
    """Every bundled surface at the default tolerance, or at the length tolerance max_error_rel
    when given; returns the reports of those meshed."""
    name = "default" if max_error_rel is None else f"--max-error-rel {max_error_rel:g}"
    tol = [] if max_error_rel is None else ["--max-error-rel", str(max_error_rel)]
    meshed = {}
    for surface in sorted(DATA.glob("*.obj")):
        s = meccano.read_surface(surface, self_intersections=False, strict=False)
        # Holes are closed (the "made valid by --fill-holes"); genus > 0 takes the polycube path.
        extra = ["--fill-holes"] if any(d["kind"] == "boundary_loop" for d in s.report["defects"]) else []
        rep, wall = run_meccano(surface, None, [*tol, *extra])
        if "failed" in rep:
            kinds = ", ".join(sorted({d["kind"] for d in s.report["defects"]}))
            print(f"{name} {surface.stem} {' '.join(extra)}: not meshed ({kinds}: {rep['failed']})")
            continue
        meshed[surface.stem] = rep
        print(f"{name} {surface.stem} {' '.join(extra)}: {rep['tets']} tets, min q1 {rep['q1']['min']:.4f}, "
              f"mean q1 {rep['q1']['mean']:.4f}, inverted {rep['inverted']}, "
              f"hausdorff {100 * rep['hausdorff_rel']:.3f}%, bound {100 * rep['hausdorff_bound_rel']:.3f}%, "
              f"{rep['times']['total']:.2f} s")
    return meshed


def print_default_lines(meshed, max_error_rel=None):
    """The survey's lines: default_* at the default, survey_* at a given length tolerance."""
    reps = list(meshed.values())
    key = "default"
    if max_error_rel is not None:
        key = "survey"
        print(f"survey_max_error_rel={max_error_rel:g}")
    print(f"{key}_surfaces={','.join(meshed)}")
    print(f"{key}_hausdorff_rel_max={max(r['hausdorff_rel'] for r in reps):.5f}")
    print(f"{key}_bound_rel_max={max(r['hausdorff_bound_rel'] for r in reps):.5f}")
    print(f"{key}_min_q1={min(r['q1']['min'] for r in reps):.4f}")
    print(f"{key}_mean_q1={min(r['q1']['mean'] for r in reps):.4f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # The paper's Table 1 sizes on nefertiti: 2e-9 gives about 197k tetrahedra, 4.5e-10 about
    # 461k, 2.6e-10 about 626k (tets ~ eps^-0.57).
    ap.add_argument("--eps-rel", type=float, nargs=3, default=[2e-9, 4.5e-10, 2.6e-10])
    ap.add_argument("--bunny-eps-rel", type=float, default=3e-8)
    ap.add_argument("--default-only", action="store_true", help="only the default-tolerance survey of data/surfaces/")
    ap.add_argument("--max-error-rel", type=float, default=None, metavar="R",
                    help="run the survey of data/surfaces/ at this length tolerance (meccano mesh --max-error-rel R) instead of the default")
    ap.add_argument("--polish-sweeps", type=int, default=0, help="pass --polish-sweeps N to every meccano run")
    args = ap.parse_args()
    if args.polish_sweeps:
        POLISH[:] = ["--polish-sweeps", str(args.polish_sweeps)]
    print(f"threads: RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', 'all')}, cores {os.cpu_count()}\n")
    if args.default_only:
        print_default_lines(default_survey(args.max_error_rel), args.max_error_rel)
        return
    nef = DATA / "nefertiti.obj"
    results = []
    for r in args.eps_rel:
        rep, wall = run_meccano(nef, r)
        show(f"meccano nefertiti --eps-rel {r:g} ({wall:.2f} s wall)", rep)
        results.append((r, rep))
    tg_rep, tg_s = run_tetgen(nef)
    show(f"TetGen -pq1.2Y nefertiti ({tg_s:.2f} s)", tg_rep)
    b_rep, _ = run_meccano(DATA / "stanford-bunny.obj", args.bunny_eps_rel, ["--fill-holes"])
    show(f"meccano bunny --fill-holes --eps-rel {args.bunny_eps_rel:g}", b_rep)
    tb_rep, tb_s = run_tetgen(DATA / "stanford-bunny.obj", fill_holes=True)
    show(f"TetGen -pq1.2Y bunny ({tb_s:.2f} s)", tb_rep)
    meshed = default_survey(args.max_error_rel)
    mid = results[1][1]
    if "failed" in mid:
        print(f"meccano_s=failed ({mid['failed']})")
        print(f"tetgen_s={tg_s:.3f}")
        print_default_lines(meshed, args.max_error_rel)
        return
    print(f"meccano_s={mid['times']['total']:.3f}")
    print(f"tetgen_s={tg_s:.3f}")
    print(f"time_ratio={mid['times']['total'] / tg_s:.3f}")
    print(f"min_q1={mid['q1']['min']:.4f}")
    print(f"mean_q1={mid['q1']['mean']:.4f}")
    print(f"inverted={mid['inverted']}")
    print(f"hausdorff_rel={mid['hausdorff_rel']:.5f}")
    print(f"peak_bytes_per_tet={mid['peak_memory_bytes'] / mid['tets']:.0f}")
    print(f"param_s={mid['times']['param']:.3f}")
    print(f"tets_per_s={mid['tets'] / mid['times']['total']:.0f}")
    print_default_lines(meshed, args.max_error_rel)


if __name__ == "__main__":
    main()
