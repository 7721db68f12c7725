"""TetGen (PyPI ``tetgen``, TetGen 1.6) on a closed surface triangulation.

Two strategies, as in the paper's Tables 3-4: *constrained* keeps the input surface exactly
(``-Y``: no Steiner points on the boundary) and *conforming* lets the quality refinement split
boundary faces. Both take TetGen's quality switch ``-q<radius-edge>/<min dihedral>``.
"""
from __future__ import annotations

import time

import numpy as np

DISTRIBUTION = "tetgen"
MODULE = "tetgen"


def mesh(vertices, faces, switches: str = "pq1.2/15Y"):
    """Tetrahedralise the solid bounded by a surface.

    vertices: #V by 3 float; faces: #F by 3 int (closed, outward).
    switches: TetGen command-line switches without the dash (``p`` = input is a PLC); ``Q``
        (quiet) is added.
    Returns (points #P by 3 float64, tets #T by 4 int64, seconds of the meshing call).
    """
    import tetgen

    gen = tetgen.TetGen(np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int32))
    t0 = time.perf_counter()
    out = gen.tetrahedralize(switches=switches + "Q")
    seconds = time.perf_counter() - t0
    return np.asarray(out[0], dtype=np.float64), np.asarray(out[1], dtype=np.int64), seconds
