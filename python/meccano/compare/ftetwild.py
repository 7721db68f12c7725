"""fTetWild (PyPI ``pytetwild``) with its defaults.

fTetWild does not keep the input surface: it meshes an envelope around it (epsilon 1e-3 of the
bounding box) at a target edge length of 1/20 of the bounding-box diagonal, so its boundary is
its own. Its tetrahedra come negatively oriented; the caller measures orientation and flips.
"""
from __future__ import annotations

import time

import numpy as np

DISTRIBUTION = "pytetwild"
MODULE = "pytetwild"


def mesh(vertices, faces):
    """Tetrahedralise the solid bounded by a surface with fTetWild's defaults.

    vertices: #V by 3 float; faces: #F by 3 int.
    Returns (points #P by 3, tets #T by 4 int64, seconds).
    """
    import pytetwild

    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int32)
    t0 = time.perf_counter()
    points, tets = pytetwild.tetrahedralize(v, f)
    seconds = time.perf_counter() - t0
    return np.asarray(points, dtype=np.float64), np.asarray(tets, dtype=np.int64), seconds
