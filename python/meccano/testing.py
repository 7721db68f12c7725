"""Meshes built in code, for tests, benchmarks and examples."""
from __future__ import annotations

import numpy as np

# The 6 Kuhn tetrahedra of a cube, as corner numbers i = x + 2y + 4z, all around the diagonal 0-7.
KUHN_TETS = np.array([[0, 1, 3, 7], [0, 3, 2, 7], [0, 2, 6, 7], [0, 6, 4, 7], [0, 4, 5, 7], [0, 5, 1, 7]])


def kuhn_grid(n: int, size: float = 1.0):
    """A structured mesh of the cube [0, size]^3: n^3 cubes of 6 positively oriented Kuhn
    tetrahedra each. Returns (points ((n+1)^3 by 3), tets (6 n^3 by 4))."""
    g = np.arange(n + 1)
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1).astype(np.float64) * (size / n)
    idx = lambda i, j, k: (i * (n + 1) + j) * (n + 1) + k  # noqa: E731
    c = np.arange(n)
    i, j, k = (a.ravel() for a in np.meshgrid(c, c, c, indexing="ij"))
    corners = np.stack([idx(i + (b & 1), j + ((b >> 1) & 1), k + ((b >> 2) & 1)) for b in range(8)], axis=1)
    tets = corners[:, KUHN_TETS].reshape(-1, 4)
    return pts, tets.astype(np.int64)
