"""The paper's quality metrics (q1 mean ratio, q2 condition number, q3 minimal dihedral angle).

One implementation, in the Rust core; these functions only coerce arrays.
"""
from __future__ import annotations

import numpy as np

from . import _core


def _arrays(points, tets):
    p = np.ascontiguousarray(points, dtype=np.float64)
    t = np.ascontiguousarray(tets, dtype=np.int64)
    return p, t


def tet_quality(points, tets):
    """Per-element quality.

    points: #P by 3 float; tets: #T by 4 int.
    Returns (q, inverted): q is #T by 3 with columns q1, q2, q3 (degrees); inverted is #T bool
    (exact orientation predicate; inverted and flat elements have q = 0).
    """
    return _core.tet_quality(*_arrays(points, tets))


def quality_report(points, tets, auto_orient: bool = True) -> dict:
    """The paper's Table 1 of a mesh: nodes, tets, boundary nodes and faces, inverted count and
    min / mean / counts below thresholds of q1, q2 (0.1, 0.2, 0.3) and q3 (10, 20, 30 degrees).

    auto_orient: a mesh whose elements are mostly negatively oriented (NETGEN's convention) is
    measured flipped; the report's ``orientation_flipped`` says so.
    """
    return _core.quality_report(*_arrays(points, tets), auto_orient)
