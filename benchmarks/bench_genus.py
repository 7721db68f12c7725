"""Benchmark of the meccano mesher on solids of genus 1 to 3 (polycube meccanos).

Solids: a torus, a torus whose tube radius varies, a double torus, plates with
2 and 3 through holes, a tube along a trefoil knot, and the rocker arm of data/surfaces. Each is
meshed at the default options as a user would, ``meccano.mesh(V, F)``: for genus > 0 the mesher
builds the polycube itself (``meccano polycube``: exact for axis-aligned solids, axis labelling for curved ones) or says
why it cannot. The solids made here also come with a polycube and the map of their surface onto
its boundary (made from it: the paper's toroid mapped onto a torus, a smoothed polycube boundary
for the double torus and the knot tube, the plates' own polycube), and are meshed with it too
(``polycube=``), reported apart.

Genus-0 references (the 3 x 3 x 1 block, Taubin-smoothed, meshed with the cube map at minimum
levels and tolerances from 0, 2e-4 to 9, 2e-7) give the time-per-tetrahedron ratio, each solid against the reference closest to
it in size.

Last lines, over the automatic runs: genus_meshed (valid meshes: 0 inverted by exact predicates),
genus_total, genus_min_q1, genus_mean_q1 (the worst over the meshed solids),
genus_hausdorff_rel_max, genus_time_ratio (slowest genus > 0 solid's seconds per tetrahedron over
the genus-0 reference's). Each run prints its stage seconds and SUS sweeps; the slowest solid is
meshed once more with its automatic polycube built apart, which gives the time ratio without the
build. A small torus's polycube is built first, untimed, so that no solid's time carries the
process's one-off imports. The same figures with the given polycubes come just before, as
given_*. Targets (printed, not asserted): genus_meshed = genus_total, min q1 >= 0.2, mean q1 >= 0.7,
Hausdorff <= 1 % of the diagonal, time ratio <= 3.

Usage: python benchmarks/bench_genus.py [--n N] [--choose first|least_distorted]
(N: grid squares per unit square, default 6; --choose: how the automatic polycube is chosen among
the labellings, default as meccano.mesh: first; the automatic rows then build it with that choice
inside their timed run)
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import meccano
from meccano.polycube import Polycube
from meccano.testing import (TOROID, axis_aligned_plate, holed_plate_cubes, knot_determinant, knot_tube_cubes, lattice_trefoil,
                             smoothed_polycube, toroid_torus)

ROOT = Path(__file__).resolve().parent.parent
DOUBLE = np.array([[x, y, 0] for x in range(5) for y in range(3) if (x, y) not in ((1, 1), (3, 1))])
BLOCK = np.array([[x, y, 0] for x in range(3) for y in range(3)])


def solids(n):
    """(name, genus, V, F, Polycube or None, why not)."""
    v, f, q = toroid_torus(n)
    yield "torus", 1, v, f, Polycube(TOROID, vertex_map=q), ""
    v, f, q = toroid_torus(n, small=lambda u: 0.8 * (1.0 + 0.5 * np.cos(u)))
    yield "torus-var", 1, v, f, Polycube(TOROID, vertex_map=q), ""
    v, f, q = smoothed_polycube(DOUBLE, n=n, iterations=40, scale=10.0)
    yield "double-torus", 2, v, f, Polycube(DOUBLE, vertex_map=q), ""
    for holes in (2, 3):
        v, f, q = axis_aligned_plate(holes, n=n)
        yield f"plate-{holes}holes", holes, v, f, Polycube(holed_plate_cubes(holes), vertex_map=q), ""
    path = lattice_trefoil(1.2)
    assert knot_determinant(path) == 3, "the lattice path must be a trefoil"
    cubes = knot_tube_cubes(path)
    v, f, q = smoothed_polycube(cubes, n=max(2, n // 2), iterations=40, scale=5.0)
    yield "knot-tube", 1, v, f, Polycube(cubes, vertex_map=q), ""
    rv, rf, _ = meccano.surface.read_surface_arrays(ROOT / "data" / "surfaces" / "rocker-arm.obj")
    yield "rocker-arm", 1, rv, rf, None, ""


def run(name, genus, v, f, pc, choose="first"):
    """Meshes one solid (pc None: automatic polycube, built with `choose`); a result row, or the
    reason it failed."""
    automatic, build_s = pc is None, None
    t0 = time.perf_counter()
    try:
        if automatic and choose != "first":  # what meccano.mesh does for genus > 0, with the choice
            pc, _ = meccano.polycube.build_polycube(v, f, choose=choose)
            build_s = time.perf_counter() - t0
        res = meccano.mesh(v, f, polycube=pc)
    except meccano.MeccanoError as e:
        return None, str(e).splitlines()[0][:160]
    s = time.perf_counter() - t0
    _, inverted = meccano.tet_quality(res.points, res.tets)
    q1 = res.quality[:, 0]
    p = res.report["polycube"]
    row = dict(name=name, genus=genus, tets=len(res.tets), inverted=int(inverted.sum()), min_q1=float(q1.min()),
               mean_q1=float(q1.mean()), h=res.report["hausdorff_rel"], s=s, per_tet=s / len(res.tets))
    print(f"  {'automatic' if automatic else 'given    '} {row['tets']:7d} tets, inverted {row['inverted']}, "
          f"q1 min {row['min_q1']:.3f} mean {row['mean_q1']:.3f}, hausdorff {100 * row['h']:.3f}% of the diagonal, "
          f"{s:.2f} s; polycube {p['cubes']} cubes, {p['charts']} charts, {p['corners']} corners, map distortion "
          f"mean {p['mean_conformal_distortion']:.2f} max {p['max_conformal_distortion']:.3g}")
    t = dict(res.report["times"], **({} if build_s is None else {"polycube": build_s}))
    print("            s: " + ", ".join(f"{k} {t[k]:.2f}" for k in ("intake", "polycube", "refine", "sus", "report") if k in t)
          + f"; SUS sweeps {res.stats['sus_sweeps']}, inverted after mapping {res.stats['inverted_after_mapping']}")
    return row, ""


def ratio(r, refs):
    """Seconds per tetrahedron over the genus-0 reference run closest in size."""
    tets, per_tet = min(refs, key=lambda x: abs(np.log(x[0] / r["tets"])))
    return r["per_tet"] / per_tet


def keys(prefix, rows, total, refs):
    """The key lines; the time ratio against the genus-0 reference run closest in size."""
    ok = [r for r in rows if r["inverted"] == 0]
    nan = float("nan")
    print(f"{prefix}_meshed={len(ok)}")
    print(f"{prefix}_total={total}")
    print(f"{prefix}_min_q1={min((r['min_q1'] for r in ok), default=nan):.3f}")
    print(f"{prefix}_mean_q1={min((r['mean_q1'] for r in ok), default=nan):.3f}")
    print(f"{prefix}_hausdorff_rel_max={max((r['h'] for r in ok), default=nan):.5f}")
    print(f"{prefix}_time_ratio={max((ratio(r, refs) for r in ok), default=nan):.2f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=6, help="grid squares per unit square of the made solids")
    ap.add_argument("--choose", choices=("first", "least_distorted"), default="first",
                    help="how the automatic polycube is chosen among the labellings (build_curved_polycube)")
    args = ap.parse_args()
    # Untimed warm-up: the first polycube build of a process imports SciPy's optimisers
    # and solvers (about 0.6 s, which the first solid's time would carry; the genus-0
    # references run last, warm).
    v, f, _ = toroid_torus(2)
    meccano.polycube.build_polycube(v, f)
    auto, given, total, total_given = [], [], 0, 0
    surfaces = {}
    for name, genus, v, f, pc, why in solids(args.n):
        total += 1
        surfaces[name] = (v, f)
        print(f"{name} (genus {genus}):")
        row, err = run(name, genus, v, f, None, args.choose)
        if row is None:
            print(f"  automatic NOT MESHED: {err}")
        else:
            auto.append(row)
        if pc is not None:
            total_given += 1
            row, err = run(name, genus, v, f, pc)
            if row is None:
                print(f"  given     FAILED: {err}")
            else:
                given.append(row)
    v, f, _ = smoothed_polycube(BLOCK, n=args.n, iterations=40, scale=10.0)
    refs = []
    for level, eps_rel in ((0, 2e-4), (0, 2e-5), (3, 2e-6), (9, 2e-7)):  # genus-0 references of several sizes
        t0 = time.perf_counter()
        ref = meccano.mesh(v, f, min_level=level, eps_rel=eps_rel)
        ref_s = time.perf_counter() - t0
        refs.append((len(ref.tets), ref_s / len(ref.tets)))
        print(f"block (genus 0, cube map, min level {level}, eps_rel {eps_rel:g}): {len(ref.tets)} tets, q1 min {ref.quality[:, 0].min():.3f} "
              f"mean {ref.quality[:, 0].mean():.3f}, {ref_s:.2f} s")
    ok = [r for r in auto if r["inverted"] == 0]
    if ok:  # the slowest solid again, its polycube built apart: what the mesher costs without the build
        slow = max(ok, key=lambda r: ratio(r, refs))
        v, f = surfaces[slow["name"]]
        t0 = time.perf_counter()
        pc, _ = meccano.polycube.build_polycube(v, f, choose=args.choose)
        build_s = time.perf_counter() - t0
        row, _ = run(slow["name"], slow["genus"], v, f, pc)
        if row is not None:
            print(f"{slow['name']} with its automatic polycube given (built apart in {build_s:.2f} s): "
                  f"time ratio without the build {ratio(row, refs):.2f}")
    print("targets: genus_meshed = genus_total, min q1 >= 0.2, mean q1 >= 0.7, hausdorff <= 1%, time ratio <= 3 "
          "(shared machine: times are noisy)")
    keys("given", given, total_given, refs)
    keys("genus", auto, total, refs)


if __name__ == "__main__":
    main()
