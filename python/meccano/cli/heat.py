"""``meccano heat SURFACE_OR_MESH --out DIR``: adaptive heat evolution on a meccano mesh that
refines and coarsens in place (the paper's Section 4).

A surface is meshed first (``meccano mesh``'s pipeline); a saved meccano mesh is read with its
forest (``meccano.load``). Writes DIR/report.json, DIR/heat.pvd (+ one VTU per saved step) and
the pictures. Exit status 0 on success, 2 for bad input (nothing is written then).
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from .._core import MeccanoError
from ..heat.adapt import HeatOptionError, HeatOptions

SURFACE_SUFFIXES = (".obj", ".stl", ".ply", ".off")
D = HeatOptions()


class NotAMeccanoMeshError(MeccanoError):
    """The mesh file holds no refinement forest, so it cannot adapt."""


def add_parser(sub):
    p = sub.add_parser("heat", help="adaptive heat evolution on a meccano mesh (refine and coarsen in place)")
    p.add_argument("input", metavar="SURFACE_OR_MESH",
                   help="closed surface (.obj .stl .ply .off: meshed first) or a meccano mesh saved with its forest")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--problem", choices=("moving-source", "manufactured"), default="moving-source",
                   help="moving-source: the paper's Gaussian source on a circle, u = 0 on the boundary and at t = 0; "
                        "manufactured: u = sin(pi t) exp(-10 |x - c|^2), c the bounding-box centre, with exact errors")
    g = p.add_argument_group("time and tolerances (normalised frame: the solid fits [-1, 1]^3, k = 1)")
    g.add_argument("--t-end", type=float, default=D.t_end, help=f"final time (default {D.t_end:g})")
    g.add_argument("--tol", type=float, default=D.tol,
                   help=f"tolerance of the L-infinity(L2) estimate; space and time tolerances default to it "
                        f"(default {D.tol:g}: the bunny run in under a minute; AMDiS's demo uses 0.01)")
    g.add_argument("--tol-space", type=float, help="tolerance of the space estimate (default --tol)")
    g.add_argument("--tol-time", type=float, help="tolerance of the time estimate (default --tol)")
    g.add_argument("--theta", type=float, default=D.theta, help="time discretisation; 1 = backward Euler, the only one")
    g.add_argument("--tau0", type=float, default=D.tau0, help=f"first time step (default {D.tau0:g})")
    g.add_argument("--tau-min", type=float, default=D.tau_min, help=f"smallest time step (default {D.tau_min:g})")
    g.add_argument("--tau-max", type=float, default=D.tau_max, help=f"largest time step (default {D.tau_max:g})")
    g.add_argument("--shrink", type=float, default=D.shrink,
                   help="factor on tau while the time estimate exceeds theta-time x tol-time (default 1/sqrt 2)")
    g.add_argument("--enlarge", type=float, default=D.enlarge,
                   help="factor on the next tau when the time estimate is below theta-enlarge x tol-time "
                        "(default sqrt 2)")
    g.add_argument("--theta-time", type=float, default=D.theta_time, help="shrink threshold (default 1)")
    g.add_argument("--theta-enlarge", type=float, default=D.theta_enlarge, help="enlarge threshold (default 0.3)")
    m = p.add_argument_group("marking and adaptation")
    m.add_argument("--marking", choices=("equidistribution", "maximum", "doerfler"), default=D.marking,
                   help="marking strategy (default equidistribution)")
    m.add_argument("--theta-refine", type=float, default=D.theta_refine,
                   help="equidistribution: refine where eta_T^2 > theta x tol^2 / N (default 0.9)")
    m.add_argument("--theta-coarsen", type=float, default=D.theta_coarsen,
                   help="equidistribution and doerfler: coarsen where c_T^2 <= theta x tol^2 / N (default 0.05)")
    m.add_argument("--coarsen-by", choices=("element", "predicted"), default=D.coarsen_by,
                   help="c_T of the coarsening mark: element = the element's own indicator (AMDiS, ALBERTA; "
                        "default), predicted = its prediction on the coarse ancestor (h doubled)")
    m.add_argument("--gamma-refine", type=float, default=D.gamma_refine,
                   help="maximum: refine where eta_T > gamma max eta (default 0.5)")
    m.add_argument("--gamma-coarsen", type=float, default=D.gamma_coarsen,
                   help="maximum: coarsen where c_T < gamma max eta (default 0.1)")
    m.add_argument("--theta-doerfler", type=float, default=D.theta_doerfler,
                   help="doerfler: refine a minimal set holding theta^2 of the squared estimate (default 0.5)")
    m.add_argument("--bisections", type=int, default=D.bisections,
                   help="bisections per mark, refining and coarsening (default 3: h/2)")
    m.add_argument("--max-space-iterations", type=int, default=D.max_space_iterations,
                   help=f"solve-estimate-refine rounds per step (default {D.max_space_iterations})")
    m.add_argument("--max-time-iterations", type=int, default=D.max_time_iterations,
                   help=f"step reductions per step (default {D.max_time_iterations})")
    m.add_argument("--max-level", type=int, default=D.max_level, help=f"no element beyond this level (default {D.max_level})")
    m.add_argument("--min-level", type=int, help="no coarsening below this level (default: never coarser than the initial mesh)")
    m.add_argument("--no-coarsen", action="store_true", help="refine only")
    m.add_argument("--no-initial-adapt", action="store_true",
                   help="start on the mesh as given (default: first refine where it does not resolve u0)")
    m.add_argument("--initial-source", action="store_true",
                   help="the initial adaptation resolves f(., 0) too (the data the run starts from when u0 = 0)")
    m.add_argument("--initial-resolution", type=float, default=D.initial_resolution,
                   help="the initial adaptation refines until each datum's relative P1 interpolation error is "
                        f"at most this (default {D.initial_resolution:g})")
    m.add_argument("--initial-floor", action="store_true",
                   help="never coarsen below the initially adapted mesh (default: below it, down to the given mesh)")
    m.add_argument("--coarsen-min-fraction", type=float, default=D.coarsen_min_fraction,
                   help="coarsen only when at least this fraction of the elements is marked (default 0.01): each "
                        "coarsening pass costs a local repair of the mesh")
    m.add_argument("--coarsen-backoff", type=int, default=D.coarsen_backoff,
                   help="steps without coarsening after a pass that removed less than 0.5 %% of the elements "
                        "(default 4)")
    e = p.add_argument_group("estimator and solver")
    e.add_argument("--norm", choices=("l2", "energy"), default=D.norm,
                   help="norm the estimator bounds: l2 = L-infinity(L2) (weights h^4, h^3), energy (h^2, h)")
    for c, what in (("c0", "element residual"), ("c1", "face jumps"), ("c2", "coarsening indicator"),
                    ("c3", "time estimate")):
        e.add_argument(f"--{c}", type=float, default=1.0, help=f"constant of the {what} (default 1)")
    e.add_argument("--cg-rtol", type=float, default=D.cg_rtol, help=f"CG relative tolerance (default {D.cg_rtol:g})")
    e.add_argument("--preconditioner", choices=("auto", "amg", "jacobi"), default=D.preconditioner,
                   help="auto: Jacobi when tau k / h^2 < --jacobi-below, else smoothed-aggregation AMG")
    e.add_argument("--jacobi-below", type=float, default=D.jacobi_below, help=f"see --preconditioner (default {D.jacobi_below:g})")
    s = p.add_argument_group("moving source (normalised frame; defaults chosen from the solid's geometry)")
    s.add_argument("--source-centre", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="circle centre in the solid's own coordinates (default: the deepest point found)")
    s.add_argument("--source-radius", type=float, help="circle radius, normalised (default: the largest that fits, <= 3 widths)")
    s.add_argument("--source-axis", type=float, nargs=3, metavar=("NX", "NY", "NZ"), help="circle normal")
    s.add_argument("--source-width", type=float, default=0.1, help="Gaussian width s, normalised (default 0.1)")
    s.add_argument("--source-amplitude", type=float, default=100.0, help="Gaussian amplitude A (default 100)")
    s.add_argument("--source-omega", type=float, default=math.pi, help="angular speed (default pi: a revolution per 2)")
    o = p.add_argument_group("meshing a surface and output")
    o.add_argument("--fill-holes", action="store_true", help="close the surface's holes before meshing")
    o.add_argument("--eps-rel", type=float, default=3e-8, help="meshing tolerance for a surface (default 3e-8: ~55k tets on the bunny)")
    o.add_argument("--save-interval", type=float, default=0.25, help="also save a VTU every this much time (default 0.25)")
    o.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def options_from(args) -> HeatOptions:
    o = HeatOptions(t_end=args.t_end, tol=args.tol, tol_space=args.tol_space, tol_time=args.tol_time, theta=args.theta,
                    tau0=args.tau0, tau_min=args.tau_min, tau_max=args.tau_max, shrink=args.shrink,
                    enlarge=args.enlarge, theta_time=args.theta_time, theta_enlarge=args.theta_enlarge,
                    marking=args.marking, theta_refine=args.theta_refine, theta_coarsen=args.theta_coarsen,
                    gamma_refine=args.gamma_refine, gamma_coarsen=args.gamma_coarsen,
                    theta_doerfler=args.theta_doerfler, coarsen_by=args.coarsen_by, bisections=args.bisections,
                    max_space_iterations=args.max_space_iterations, max_time_iterations=args.max_time_iterations,
                    max_level=args.max_level, min_level=args.min_level, coarsen=not args.no_coarsen,
                    initial_adapt=not args.no_initial_adapt, initial_source=args.initial_source, initial_resolution=args.initial_resolution,
                    initial_floor=args.initial_floor,
                    coarsen_min_fraction=args.coarsen_min_fraction, coarsen_backoff=args.coarsen_backoff,
                    norm=args.norm,
                    c0=args.c0, c1=args.c1, c2=args.c2, c3=args.c3, cg_rtol=args.cg_rtol,
                    jacobi_below=args.jacobi_below, preconditioner=args.preconditioner,
                    snapshot_times=tuple(x for x in (0.5, 1.0, 1.5) if x < args.t_end),
                    save_interval=args.save_interval)
    return o.resolved()


def load_mesh(path: str, fill_holes: bool, eps_rel: float, progress: bool):
    """The AdaptiveMesh of a surface (meshed) or of a saved meccano mesh."""
    import meccano

    p = Path(path)
    if not p.exists():
        raise MeccanoError(f"{path}: no such file")
    if p.suffix.lower() in SURFACE_SUFFIXES:
        from ..surface import read_surface_arrays

        v, f, _ = read_surface_arrays(p)
        res = meccano.mesh(v, f, eps_rel=eps_rel, fill_holes=fill_holes, progress=progress)
        am = getattr(res, "adaptive", res)
        if not hasattr(am, "refine"):
            raise NotAMeccanoMeshError("this build's meccano.mesh returns no AdaptiveMesh (issue 14, item 1)")
        return am
    load = getattr(meccano, "load", None)
    if load is None:
        raise NotAMeccanoMeshError(f"{path}: reading saved meccano meshes needs meccano.load (issue 14, item 1)")
    try:
        return load(str(p))
    except MeccanoError as e:
        raise NotAMeccanoMeshError(
            f"{path}: not a meccano mesh with its refinement forest ({e}); a mesh from another generator cannot "
            f"adapt: give the surface itself (`meccano heat SURFACE.obj ...`), or save one with "
            f"meccano.mesh(...).adaptive.save(path)") from None


def build_problem(args, mesh, frame):
    from ..heat.problems import HeatProblemError, Manufactured, MovingSource, check_circle, choose_circle

    pts = frame.to_local(mesh.points)
    if args.problem == "manufactured":
        return Manufactured(), {"axis": 2, "value": 0.0}
    width = args.source_width
    for name in ("source_width", "source_amplitude", "source_omega"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            raise HeatOptionError(f"--{name.replace('_', '-')} must be positive, got {v}")
    if args.source_radius is not None and not args.source_radius > 0:
        raise HeatOptionError(f"--source-radius must be positive, got {args.source_radius}")
    if args.source_centre is not None:
        c = frame.to_local(np.asarray(args.source_centre)[None])[0]
        axis = np.asarray(args.source_axis if args.source_axis is not None else (0.0, 0.0, 1.0))
        if not np.linalg.norm(axis) > 0:
            raise HeatOptionError("--source-axis must be a non-zero vector")
        radius = args.source_radius if args.source_radius is not None else 2 * width
    else:
        c, radius, axis = choose_circle(pts, mesh.tets, mesh.boundary, width, margin=2 * width)
        if args.source_radius is not None:
            radius = args.source_radius
        if args.source_axis is not None:
            axis = np.asarray(args.source_axis, dtype=float)
    prob = MovingSource(c, radius, width, args.source_amplitude, args.source_omega, axis)
    check_circle(prob, pts, mesh.tets, mesh.boundary, margin=2 * width)
    ax = int(np.argmax(np.abs(prob.axis)))
    return prob, {"axis": ax, "value": float(prob.c0[ax])}


def run(args) -> int:
    import meccano
    from ..heat.adapt import run_heat
    from ..heat.output import ERROR_KEYS, STEP_KEYS, Snapshots, pictures, write_json
    from ..heat.problems import Frame

    opts = options_from(args)  # typed errors before any work
    if args.save_interval is not None and not args.save_interval > 0:
        raise HeatOptionError(f"--save-interval must be positive, got {args.save_interval}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise MeccanoError(f"--out {out}: exists and is not a folder")
    t0 = time.perf_counter()
    mesh = load_mesh(args.input, args.fill_holes, args.eps_rel, not args.quiet)
    t_mesh = time.perf_counter() - t0
    frame = Frame.of(mesh.points)
    problem, cut = build_problem(args, mesh, frame)
    out.mkdir(parents=True, exist_ok=True)
    snaps = Snapshots(out, frame, picture_times=(0.5, 1.0, 1.5))
    t1 = time.perf_counter()
    res = run_heat(mesh, problem, frame, opts, on_snapshot=snaps, progress=not args.quiet)
    heat_s = time.perf_counter() - t1
    keys = STEP_KEYS + (ERROR_KEYS if problem.has_exact else ())
    steps = [{k: s[k] for k in keys} for s in res.steps]
    from dataclasses import asdict

    report = {"input": str(args.input), "problem": problem.describe(),
              "frame": {"origin": frame.origin, "unit": frame.unit},
              "options": {k: v for k, v in asdict(opts).items()},
              "summary": summarize(res, heat_s, t_mesh, problem.has_exact), "steps": steps}
    write_json(out / "report.json", report)
    pictures(out, res.steps, snaps, res.summary["initial_quality"], cut["axis"], cut["value"],
             q1_times=tuple(x for x in (0.0, 0.5, 1.0, 1.5, 4.0) if x <= args.t_end))
    sm = report["summary"]
    print(f"meccano heat: {sm['steps']} steps to t = {args.t_end:g} in {heat_s:.1f} s; tets {sm['tets_initial']} -> "
          f"max {sm['tets_max']} -> {sm['tets_final']}; min q1 {sm['min_q1_initial']:.3f} -> {sm['min_q1_run']:.3f}; "
          f"wrote {out}/report.json, heat.pvd ({len(snaps.entries)} VTU), pictures")
    return 0


def summarize(res, heat_s, mesh_s, has_exact) -> dict:
    st = res.steps
    q0 = res.summary["initial_quality"]
    n = max(len(st), 1)
    sm = {"heat_s": heat_s, "mesh_s": mesh_s, "steps": len(st),
          "solve_s_per_step": sum(s["solve_s"] for s in st) / n,
          "assemble_s_per_step": sum(s["assemble_s"] for s in st) / n,
          "estimate_s_per_step": sum(s["estimate_s"] for s in st) / n,
          "adapt_s_per_step": sum(s["adapt_s"] for s in st) / n,
          "tets_initial": q0["tets"], "tets_max": max([s["tets"] for s in st] + [q0["tets"]]),
          "tets_final": st[-1]["tets"] if st else q0["tets"],
          "dofs_max": max([s["nodes"] for s in st] + [q0["nodes"]]), "dofs_final": st[-1]["nodes"] if st else q0["nodes"],
          "spacetime_dofs": int(sum(s["nodes"] for s in st)),
          "min_q1_initial": q0["min_q1"], "mean_q1_initial": q0["mean_q1"],
          "min_q1_run": min([s["min_q1"] for s in st] + [q0["min_q1"]]),
          "mean_q1_min": min([s["mean_q1"] for s in st] + [q0["mean_q1"]])}
    if has_exact and st:
        eff = effectivity(st)
        sm.update({"error_linf_l2": max(s["error_l2"] for s in st), "effectivity_min": float(eff.min()),
                   "effectivity_max": float(eff.max())})
    return sm


def effectivity(steps, key="error_l2_interval") -> np.ndarray:
    """Per step n: max_{k<=n} (eta_space + eta_time + eta_coarsen)_k over the true L-infinity(0, t_n; L2)
    error of the backward-Euler (dG(0)) solution, max_{k<=n} of ``error_l2_interval`` (the
    error over all of (t_{k-1}, t_k], where the discrete solution is U^k): the quantity the
    Eriksson-Johnson estimate bounds. ``key="error_l2"`` compares with the error at the
    time nodes only instead."""
    eta = np.maximum.accumulate([s["eta_space"] + s["eta_time"] + s.get("eta_coarsen", 0.0) for s in steps])
    err = np.maximum.accumulate([s[key] for s in steps])
    return eta / err
