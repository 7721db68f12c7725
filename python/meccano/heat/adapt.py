"""The implicit adaptive strategy of type A (Baensch 1993, as ALBERTA's ADAPT_INSTAT and AMDiS's
AdaptInstationary implement it) for backward Euler with a variable step.

Per time step, from the accepted mesh and solution of the previous step:
  1. COARSEN where the previous step's coarsening indicator is under its threshold (when at
     least ``coarsen_min_fraction`` of the elements are marked, and not for ``coarsen_backoff``
     steps after a pass that removed less than 0.5 % of the elements);
  2. repeat: SOLVE on the current mesh; ESTIMATE eta_time: if it exceeds theta_time tol_time,
     shrink tau by ``shrink`` and solve again; ESTIMATE eta_space: stop when it is under
     tol_space, else MARK and REFINE (each mark ``bisections`` bisections), transferring U_old
     (and the last U as the warm start) exactly;
  3. accept; enlarge tau by ``enlarge`` for the next step when eta_time < theta_enlarge tol_time.
The step lands exactly on the snapshot times and on t_end.

Before the first step (``initial_adapt``, on by default, as ALBERTA's adapt_method_instat adapts
the macro mesh to the initial data before it steps): the mesh is refined where it does not
resolve u0, and with ``initial_source`` also f(., 0) (to first order the first step's U is
u0 + tau (f + Laplace u0): the data the evolution starts from when u0 = 0). Each datum g that is
not zero is refined by equidistribution of its P1 interpolation error until ||g - I g|| <=
initial_resolution ||g||. The source is not in the default: on the bunny run (u0 = 0) it refines
around the source's starting point, and the run's adapt time grows by a quarter (4.3-4.6 s
against 6.3 s for the same steps, load 10) for no gain in its figures. The estimator's constant
holds in its asymptotic range only: the steady Gaussian of the space constant's derivation
(estimator.py) has its estimate within 1.35 of the sines' ratio from 6 cubes a side on, where
its relative interpolation error is 0.29, and 2.3 times it on 4 cubes (0.39): hence 0.3. The
test is relative (a shape criterion, scale-free in g). The coarsening floor stays the given
mesh's, so these elements coarsen again when the indicators allow (``initial_floor``: the
adapted mesh's instead, which keeps them for the whole run).
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from .._core import MeccanoError, UntanglingError
from ..quality import tet_quality
from .estimator import coarsening_error, errors, estimate, interpolation_error2
from .marking import COARSEN_BY, STRATEGIES, Marking
from .solver import StepSolver, mesh_system


class HeatOptionError(MeccanoError):
    """An option of the heat solver is out of range or inconsistent with the others."""


@dataclass
class HeatOptions:
    t_end: float = 4.0
    tol: float = 0.03                  # total; space and time tolerances default to it
    tol_space: float | None = None
    tol_time: float | None = None
    theta: float = 1.0                 # time discretisation (1 = backward Euler; the only one)
    tau0: float = 0.01
    tau_min: float = 1e-5
    tau_max: float = 0.1
    shrink: float = 1.0 / math.sqrt(2.0)
    enlarge: float = math.sqrt(2.0)
    theta_time: float = 1.0            # shrink while eta_time > theta_time tol_time
    theta_enlarge: float = 0.3         # enlarge when eta_time < theta_enlarge tol_time
    marking: str = "equidistribution"
    theta_refine: float = 0.9
    theta_coarsen: float = 0.05
    gamma_refine: float = 0.5
    gamma_coarsen: float = 0.1
    theta_doerfler: float = 0.5
    coarsen_by: str = "element"        # the coarsening mark's indicator (marking.py)
    initial_adapt: bool = True         # refine where the mesh does not resolve u0 ...
    initial_source: bool = False       # ... and f(., 0)
    initial_resolution: float = 0.3    # ... to this relative P1 interpolation error
    initial_floor: bool = False        # True: no element coarser than the initially adapted mesh
    bisections: int = 3
    max_space_iterations: int = 8
    max_time_iterations: int = 30
    max_level: int = 40
    min_level: int | None = None       # None: no element coarser than the initial mesh there
    coarsen: bool = True
    coarsen_min_fraction: float = 0.01  # coarsen only when at least this fraction is marked
    coarsen_backoff: int = 4            # steps without coarsening after a pass that removed < 0.5 %
    adapt: bool = True                 # False: the mesh stays as given (uniform runs)
    norm: str = "l2"
    c0: float = 1.0
    c1: float = 1.0
    c2: float = 1.0
    c3: float = 1.0
    cg_rtol: float = 1e-9
    jacobi_below: float = 100.0
    preconditioner: str = "auto"
    snapshot_times: tuple = ()
    save_interval: float | None = None  # also save a VTU at every multiple of it

    def resolved(self) -> "HeatOptions":
        o = HeatOptions(**asdict(self))
        o.tol_space = o.tol if o.tol_space is None else o.tol_space
        o.tol_time = o.tol if o.tol_time is None else o.tol_time
        o.check()
        return o

    def check(self):
        pos = ["t_end", "tol", "tau0", "tau_min", "tau_max", "theta_refine", "c0", "c1", "c2", "c3", "cg_rtol",
               "jacobi_below", "theta_time", "theta_enlarge", "gamma_refine", "theta_doerfler", "initial_resolution"]
        for name in pos + ["tol_space", "tol_time"]:
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise HeatOptionError(f"--{name.replace('_', '-')} must be a positive number, got {v!r}")
        for name in ("theta_coarsen", "gamma_coarsen", "coarsen_min_fraction"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise HeatOptionError(f"--{name.replace('_', '-')} must be >= 0, got {v!r}")
        if self.theta != 1.0:
            raise HeatOptionError(f"--theta {self.theta}: only backward Euler (theta = 1) is implemented")
        if not 0 < self.shrink < 1:
            raise HeatOptionError(f"--shrink must be in (0, 1), got {self.shrink}")
        if not self.enlarge >= 1:
            raise HeatOptionError(f"--enlarge must be >= 1, got {self.enlarge}")
        if not self.tau_min <= self.tau0 <= self.tau_max:
            raise HeatOptionError(f"need --tau-min <= --tau0 <= --tau-max, got {self.tau_min} <= {self.tau0} <= "
                                  f"{self.tau_max}")
        if self.tau0 > self.t_end:
            raise HeatOptionError(f"--tau0 {self.tau0} is longer than the run (--t-end {self.t_end})")
        if self.theta_enlarge >= self.theta_time:
            raise HeatOptionError(f"--theta-enlarge ({self.theta_enlarge}) must be below --theta-time "
                                  f"({self.theta_time}), else the step oscillates")
        if self.theta_coarsen >= self.theta_refine:
            raise HeatOptionError(f"--theta-coarsen ({self.theta_coarsen}) must be below --theta-refine "
                                  f"({self.theta_refine}), else elements are refined and coarsened in turn")
        if self.marking not in STRATEGIES:
            raise HeatOptionError(f"--marking must be one of {', '.join(STRATEGIES)}, got {self.marking!r}")
        if self.coarsen_by not in COARSEN_BY:
            raise HeatOptionError(f"--coarsen-by must be one of {', '.join(COARSEN_BY)}, got {self.coarsen_by!r}")
        if self.norm not in ("l2", "energy"):
            raise HeatOptionError(f"--norm must be l2 or energy, got {self.norm!r}")
        if self.preconditioner not in ("auto", "amg", "jacobi"):
            raise HeatOptionError(f"--preconditioner must be auto, amg or jacobi, got {self.preconditioner!r}")
        if not (isinstance(self.coarsen_backoff, (int, np.integer)) and self.coarsen_backoff >= 0):
            raise HeatOptionError(f"--coarsen-backoff must be a non-negative integer, got {self.coarsen_backoff!r}")
        for name in ("bisections", "max_space_iterations", "max_time_iterations", "max_level"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= (0 if name == "max_space_iterations" else 1)):
                raise HeatOptionError(f"--{name.replace('_', '-')} must be a positive integer, got {v!r}")
        if self.min_level is not None and not (isinstance(self.min_level, (int, np.integer)) and self.min_level >= 0):
            raise HeatOptionError(f"--min-level must be a non-negative integer, got {self.min_level!r}")
        if self.save_interval is not None and not self.save_interval > 0:
            raise HeatOptionError(f"--save-interval must be positive, got {self.save_interval}")
        for s in self.snapshot_times:
            if not 0 <= s <= self.t_end:
                raise HeatOptionError(f"snapshot time {s} is outside [0, t_end = {self.t_end}]")


@dataclass
class HeatRun:
    steps: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)


def _quality(points, tets):
    q1 = tet_quality(points, tets)[0][:, 0]
    return {"min_q1": float(q1.min()), "mean_q1": float(q1.mean()),
            "pct_q1_below_0.1": float(100.0 * (q1 < 0.1).mean()),
            "pct_q1_below_0.2": float(100.0 * (q1 < 0.2).mean()),
            "pct_q1_below_0.3": float(100.0 * (q1 < 0.3).mean())}, q1


def element_min(node_values, tets) -> np.ndarray:
    """#T: the least of each tetrahedron's 4 node values (column by column: a 2-D gather and
    min(axis=1) took 16 times as long on the bunny's 150k tetrahedra)."""
    tets = np.asarray(tets)
    out = node_values[tets[:, 0]]
    for j in (1, 2, 3):
        np.minimum(out, node_values[tets[:, j]], out=out)
    return out


def _level_floor(mesh) -> np.ndarray:
    """#P: the finest level among each node's tetrahedra (the coarsening floor's node field)."""
    floor = np.zeros(len(mesh.points))
    np.maximum.at(floor, np.asarray(mesh.tets).ravel(), np.repeat(np.asarray(mesh.level, dtype=np.float64), 4))
    return floor


def _initial_adaptation(mesh, problem, frame, o, marking, floor, changed):
    """Refines ``mesh`` until it resolves u0 (and f(., 0) with ``o.initial_source``) to
    ``o.initial_resolution`` (module docstring). Returns the coarsening floor on the new mesh and what was done."""
    from .. import fem

    done = {"rounds": 0, "tets_before": int(len(mesh.tets)), "relative_error": {}, "seconds": 0.0}
    t0 = time.perf_counter()
    for _ in range(o.max_space_iterations):
        pts = frame.to_local(mesh.points)
        tets = np.asarray(mesh.tets, dtype=np.int64)
        qp = fem.quadrature_points(pts, tets)
        marks = np.zeros(len(tets), dtype=bool)
        data = [("u0", problem.initial(pts), problem.initial(qp))]
        if o.initial_source:
            data.append(("f0", problem.source(pts, 0.0), problem.source(qp, 0.0)))
        for name, at_points, at_qpoints in data:
            e2, norm2 = interpolation_error2(pts, tets, qp, at_points, at_qpoints)
            if norm2 <= 0.0:
                continue
            rel = float(np.sqrt(e2.sum() / norm2))
            done["relative_error"][name] = rel
            if rel > o.initial_resolution:
                marks |= marking.refine(e2, o.initial_resolution * np.sqrt(norm2))
        marks &= np.asarray(mesh.level) + o.bisections <= o.max_level
        if not marks.any():
            break
        try:
            floor = np.asarray(mesh.refine(marks.astype(np.int64) * o.bisections, data=floor[:, None]))[:, 0].copy()
        except UntanglingError:
            break  # the mesh could not stay valid and is unchanged: start on it
        changed()
        done["rounds"] += 1
    done["tets_after"] = int(len(mesh.tets))
    done["seconds"] = time.perf_counter() - t0
    return floor, done


def run_heat(mesh, problem, frame, options: HeatOptions, *, on_snapshot=None, progress=False) -> HeatRun:
    """Run the adaptive heat evolution on ``mesh`` (an AdaptiveMesh: points, tets, boundary,
    level, refine, coarsen), in ``frame`` (points are normalised by it). ``on_snapshot(t, points,
    tets, u, q1, level, tag)`` is called at t = 0, the snapshot and save times and t_end.

    BLAS runs single-threaded meanwhile: CG's vector operations are too small to share, and a
    threaded OpenBLAS on a busy machine made each dot product 300 times slower (4 ms against
    14 us for 14k unknowns, measured); the Rust core keeps its own threads."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _run(mesh, problem, frame, options.resolved(), on_snapshot, progress)


def _run(mesh, problem, frame, o, on_snapshot, progress) -> HeatRun:
    marking = Marking(o.marking, o.theta_refine, o.theta_coarsen, o.gamma_refine, o.gamma_coarsen, o.theta_doerfler,
                      o.coarsen_by)
    solver = StepSolver(rtol=o.cg_rtol, jacobi_below=o.jacobi_below, preconditioner=o.preconditioner)
    # Coarsening floor: with no --min-level, no element becomes coarser than the initial mesh
    # where it lies (the initial mesh carries the surface's resolution). Each node carries the
    # finest initial level around it as a P1 field through every adapt (interpolated on
    # refinement, kept on coarsening); an element's floor is the least of its nodes', which is
    # at least the level of the initial element it descends from.
    lev0 = np.asarray(mesh.level, dtype=np.float64)
    if o.min_level is None:
        floor = _level_floor(mesh)
    else:
        floor = np.full(len(mesh.points), float(o.min_level))
    min_level = int(lev0.min()) if o.min_level is None else o.min_level
    state = {"version": 0, "system": None, "quality": None}

    def current():
        if state["system"] is None:
            pts = frame.to_local(mesh.points)
            tets = np.asarray(mesh.tets, dtype=np.int64)
            state["system"] = mesh_system(pts, tets, np.asarray(mesh.boundary, dtype=bool), problem.k)
            state["quality"] = None
        return state["system"]

    def changed():
        state["version"] += 1
        state["system"] = None

    def quality():
        if state["quality"] is None:
            s = current()
            state["quality"] = _quality(s.points, s.tets)
        return state["quality"]

    run = HeatRun()
    t = 0.0
    if o.adapt and o.initial_adapt:
        floor, run.summary["initial_adapt"] = _initial_adaptation(mesh, problem, frame, o, marking, floor, changed)
        if o.initial_floor and o.min_level is None:
            floor = _level_floor(mesh)
    sys0 = current()
    u = problem.initial(sys0.points)
    u[sys0.boundary] = problem.boundary(sys0.points[sys0.boundary], 0.0)
    stops = sorted({float(s) for s in o.snapshot_times if s > 0} | {o.t_end})
    if o.save_interval:
        stops = sorted(set(stops) | {float(x) for x in np.arange(o.save_interval, o.t_end, o.save_interval)})
    if on_snapshot is not None:
        q, q1 = quality()
        on_snapshot(0.0, sys0.points, sys0.tets, u, q1, np.asarray(mesh.level), "initial")
    run.summary["initial_quality"] = {**quality()[0], "tets": int(len(sys0.tets)), "nodes": int(len(sys0.points))}
    run.summary["min_level"] = min_level
    tau_nominal = o.tau0
    last = None
    skip_coarsen = 0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=o.t_end, desc="meccano heat", unit="t", bar_format="{l_bar}{bar}| t={n:.3f}/{total:g} {postfix}")
    try:
        while t < o.t_end * (1 - 1e-12):
            timing = {"assemble_s": 0.0, "solve_s": 0.0, "estimate_s": 0.0, "adapt_s": 0.0}
            eta_coarsen = 0.0
            coarsened = None
            cg = 0
            # 1. coarsen from the previous step's indicators
            skip_coarsen = max(skip_coarsen - 1, 0)
            if o.adapt and o.coarsen and last is not None and skip_coarsen == 0:
                # MARK (timed with the estimate, as the refinement's marks are)
                te = time.perf_counter()
                lev = np.asarray(mesh.level)
                cm = marking.coarsen(last.coarsen2, last.eta2, o.tol_space) & (lev - o.bisections >= element_min(floor, mesh.tets) - 1e-9)
                timing["estimate_s"] += time.perf_counter() - te
                ta = time.perf_counter()
                # A coarsening pass costs the mesh a repair pass over the whole patch set, so it
                # runs only when it can remove a noticeable share of the elements.
                if cm.any() and cm.mean() >= o.coarsen_min_fraction:
                    n_before = len(lev)
                    fine = (np.asarray(mesh.unit), np.asarray(mesh.node_keys), np.asarray(mesh.leaf_of_tet), current().M, u)
                    try:
                        both = np.asarray(mesh.coarsen(cm.astype(np.int64) * o.bisections, data=np.stack([u, floor], 1)))
                    except UntanglingError:
                        # The mesh could not be kept valid after this coarsening and is unchanged.
                        skip_coarsen = o.coarsen_backoff + 1
                    else:
                        u, floor = both[:, 0].copy(), both[:, 1].copy()
                        changed()
                        coarsened = fine
                        if len(mesh.tets) > 0.995 * n_before:
                            skip_coarsen = o.coarsen_backoff + 1  # the patches that could merge have merged
                timing["adapt_s"] += time.perf_counter() - ta
            if coarsened is not None:
                # The error the coarsening's injection made (the estimate's C2 term).
                te = time.perf_counter()
                eta_coarsen = o.c2 * coarsening_error(*coarsened, np.asarray(mesh.unit), np.asarray(mesh.node_keys),
                                                      np.asarray(mesh.tets, dtype=np.int64),
                                                      np.asarray(mesh.leaf_of_tet), u)
                timing["estimate_s"] += time.perf_counter() - te
            nxt = next(s for s in stops if s > t * (1 + 1e-12) + 1e-15)
            u_old = u
            x0 = u
            tau = tau_nominal
            accepted = False
            for _ in range(o.max_time_iterations):
                tau_eff = min(tau, nxt - t)
                if nxt - t - tau_eff < 0.25 * tau_eff and nxt - t > tau_eff:
                    tau_eff = 0.5 * (nxt - t)
                if nxt - t - tau_eff < 1e-12 * max(1.0, nxt):
                    tau_eff = nxt - t
                t_new = t + tau_eff
                for it in range(o.max_space_iterations + 1):
                    s = current()
                    timing["assemble_s"] += s.assemble_s
                    s.assemble_s = 0.0
                    r = solver.step(s, state["version"], problem, u_old, t_new, tau_eff, x0=x0)
                    timing["assemble_s"] += r.assemble_s
                    timing["solve_s"] += r.solve_s
                    cg += r.cg_iterations
                    te = time.perf_counter()
                    est = estimate(s.points, s.tets, r.u, u_old, tau_eff, r.f_at_points, k=problem.k, norm=o.norm,
                                   c0=o.c0, c1=o.c1, c2=o.c2, c3=o.c3)
                    timing["estimate_s"] += time.perf_counter() - te
                    if est.eta_time > o.theta_time * o.tol_time and tau_eff * o.shrink >= o.tau_min:
                        break  # shrink the step
                    if not o.adapt or est.eta_space <= o.tol_space or it == o.max_space_iterations:
                        accepted = True
                        break
                    te = time.perf_counter()
                    rm = marking.refine(est.eta2, o.tol_space) & (np.asarray(mesh.level) + o.bisections <= o.max_level)
                    timing["estimate_s"] += time.perf_counter() - te
                    if not rm.any():
                        accepted = True
                        break
                    ta = time.perf_counter()
                    try:
                        both = np.asarray(mesh.refine(rm.astype(np.int64) * o.bisections,
                                                      data=np.stack([u_old, r.u, floor], 1)))
                    except UntanglingError:
                        # The mesh could not be kept valid after this refinement and is
                        # unchanged: the step is taken on the current mesh.
                        timing["adapt_s"] += time.perf_counter() - ta
                        accepted = True
                        break
                    u_old, x0, floor = both[:, 0].copy(), both[:, 1].copy(), both[:, 2].copy()
                    changed()
                    timing["adapt_s"] += time.perf_counter() - ta
                if accepted:
                    break
                tau = tau * o.shrink
                x0 = r.u if len(r.u) == len(u_old) else u_old
            if not accepted:
                raise MeccanoError(f"time step not accepted after {o.max_time_iterations} reductions at t = {t:g} "
                                   f"(tau = {tau:g}): raise --tol-time or lower --tau-min")
            u = r.u
            t = t_new
            tau_nominal = tau
            if est.eta_time < o.theta_enlarge * o.tol_time:
                tau_nominal = min(tau_nominal * o.enlarge, o.tau_max)
            s = current()
            qd, q1 = quality()
            step = {"t": t, "tau": tau_eff, "nodes": int(len(s.points)), "tets": int(len(s.tets)),
                    "eta_space": est.eta_space, "eta_time": est.eta_time, "eta_coarsen": eta_coarsen, **qd, "cg_iterations": int(cg), **timing}
            if problem.has_exact:
                step["error_l2"], step["error_h1"] = errors(s.points, s.tets, u, problem, t, s.qpoints)
                # Backward Euler is the dG(0) method: its solution is U^n on all of (t_{n-1}, t_n],
                # and the L-infinity(L2) error over the step is the larger of ||u - U^n|| at its
                # two ends (||u(t) - U^n||^2 is convex in t to leading order).
                step["error_l2_interval"] = max(step["error_l2"],
                                                errors(s.points, s.tets, u, problem, t - tau_eff, s.qpoints)[0])
            run.steps.append(step)
            last = est
            if on_snapshot is not None and abs(t - nxt) < 1e-12 * max(1.0, nxt):
                on_snapshot(t, s.points, s.tets, u, q1, np.asarray(mesh.level), "step")
            if bar is not None:
                bar.update(t - bar.n)
                bar.set_postfix_str(f"tau={tau_eff:.2g} tets={len(s.tets)}")
    finally:
        if bar is not None:
            bar.close()
    run.summary["final_u"] = u
    return run
