"""Simultaneous untangling and smoothing (SUS) of tetrahedral meshes, in the Rust core.

One regularised objective per free node (Escobar et al. 2003) both untangles an inverted mesh
and smooths a valid one; boundary nodes stay fixed.
"""
from __future__ import annotations

import numpy as np

from . import _core
from ._core import MeccanoError

METRICS = ("mean_ratio", "condition_number")


def _fixed_mask(fixed, n: int) -> np.ndarray:
    if fixed is None:
        return np.zeros(0, dtype=bool)
    f = np.asarray(fixed)
    if f.dtype == bool:
        if f.shape != (n,):
            raise MeccanoError(f"fixed: a boolean mask must have one flag per point ({n}), got shape {f.shape}")
        return np.ascontiguousarray(f)
    if f.size and not np.issubdtype(f.dtype, np.integer):
        raise MeccanoError(f"fixed must be a boolean mask or an array of point indices, got dtype {f.dtype}")
    idx = f.astype(np.int64).ravel()
    bad = idx[(idx < 0) | (idx >= n)]
    if bad.size:
        raise MeccanoError(f"fixed: point index {int(bad[0])} is out of range (there are {n} points)")
    mask = np.zeros(n, dtype=bool)
    mask[idx] = True
    return mask


def smooth(points, tets, sweeps: int = 60, fixed=None, metric: str = "mean_ratio", power: float = 1.0, epsilon: float = 1e-2,
           tolerance: float = 1e-3, stall_sweeps: int = 15, newton_iterations: int = 1):
    """Untangle and smooth a tetrahedral mesh by moving its inner nodes.

    points: #P by 3 float; tets: #T by 4 int (positively oriented where valid).
    sweeps: cap on the number of sweeps over all free nodes.
    fixed: nodes that must not move, as a #P bool mask or an index array; boundary nodes
        (on faces that belong to one element) are always fixed.
    metric: "mean_ratio" (q1) or "condition_number" (q2).
    power: p of the node objective, the sum over the node's elements of distortion^p (1: the
        plain sum; larger weights the worst elements more).
    epsilon: eps of the delta rule, in units of the mean sigma.
    tolerance: once no element is inverted, stop when the mean quality changes by less than this
        fraction in a sweep (0 runs all ``sweeps``).
    stall_sweeps: while elements are inverted, stop after this many sweeps without progress.
    newton_iterations: Newton steps per node visit.

    Returns (new_points #P by 3, log): log is a list of dicts, one per sweep (sweep 0 = input),
    with keys sweep, delta, inverted, min_q1, mean_q1, min_q2, mean_q2, moved_nodes,
    max_relative_move, seconds, and "stop" (why the run ended) on the last entry.
    The input arrays are not modified.
    """
    if metric not in METRICS:
        raise MeccanoError(f"metric must be one of {METRICS}, got {metric!r}")
    if int(sweeps) < 0:
        raise MeccanoError(f"sweeps must be >= 0, got {sweeps}")
    p = np.ascontiguousarray(points, dtype=np.float64)
    t = np.ascontiguousarray(tets, dtype=np.int64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise MeccanoError(f"points must be an N by 3 array, got shape {p.shape}")
    mask = _fixed_mask(fixed, len(p))
    new, log, stop = _core.sus_smooth(p, t, mask, int(sweeps), metric, float(power), float(epsilon), float(tolerance),
                                      int(stall_sweeps), int(newton_iterations))
    log[-1]["stop"] = stop
    return new, log
