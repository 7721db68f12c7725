"""A vertex of very high valence (the poles of a latitude-longitude sphere, the corpus's
`valence` family): its fan's long needle triangles cross Pi's index diagonally. Before the
index put each triangle only into the cells it overlaps, valence 300 spent 314 s of a 322 s
mesh building the index; valence 2000 did not finish in 300 s."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import meccano

sys.path.insert(0, str(Path(__file__).resolve().parent))
from batch_surfaces import uv_sphere  # noqa: E402


def test_poles_of_valence_300_mesh():
    v, f = uv_sphere(12, 300, (1.0, 1.0, 2.0))
    assert meccano.cube_map(v, f).is_bijective()
    res = meccano.mesh(v, f)
    assert res.report["inverted"] == 0
    assert res.quality[:, 0].min() > 0
    assert res.report["hausdorff_rel"] < 0.05


def _distance_to_triangles(p, v, f, chunk=256):
    """Each point's distance to the nearest triangle (numpy; the closest point by regions)."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    out = np.empty(len(p))
    for s in range(0, len(p), chunk):
        x = p[s:s + chunk, None, :]
        # distance to the plane where the projection falls inside the triangle, else to the edges
        d = np.einsum("ptk,tk->pt", x - a, n)
        y = x - d[..., None] * n
        inside = np.ones(d.shape, bool)
        for u, w in ((a, b), (b, c), (c, a)):
            inside &= np.einsum("ptk,tk->pt", np.cross(w - u, y - u), n) >= 0
        best = np.where(inside, np.abs(d), np.inf)
        for u, w in ((a, b), (b, c), (c, a)):
            e = w - u
            t = np.clip(np.einsum("ptk,tk->pt", x - u, e) / np.einsum("tk,tk->t", e, e), 0, 1)
            best = np.minimum(best, np.linalg.norm(x - (u + t[..., None] * e), axis=2))
        out[s:s + chunk] = best.min(axis=1)
    return out


def test_a_needle_fan_sphere_meshes_with_a_later_labelling():
    """Six latitude bands by 200 longitudes (two poles of valence 200): every cube orientation of
    the Tutte-sphere labelling leaves elements inverted at the level cap (7, 4 and 7 of 27,020 to
    45,114: the map folds chord triangles along the fan's spokes next to a cube edge, at every
    level); the flow labelling's map, tried after them, meshes it."""
    v, f = uv_sphere(6, 200)
    res = meccano.mesh(v, f)
    assert res.report["inverted"] == 0  # exact orientation predicate
    assert res.quality[:, 0].min() > 0.1
    assert res.report["hausdorff_rel"] < 0.02
    b = np.asarray(res.boundary, bool)
    diag = np.linalg.norm(v.max(0) - v.min(0))
    assert _distance_to_triangles(np.asarray(res.points)[b], v, f).max() < 1e-9 * diag

