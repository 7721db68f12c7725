"""Measuring every mesh the same way: orientation made positive, unused points dropped, the
paper's metrics by meccano's one implementation, and whether the mesh is really a tetrahedral
mesh of the input surface."""
from __future__ import annotations

import numpy as np

from .. import _core
from ..quality import quality_report, tet_quality


def tet_volumes(points, tets):
    """Signed volumes (#T) of tetrahedra, positive for positive orientation."""
    a, b, c, d = (points[tets[:, i]] for i in range(4))
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0


def enclosed_volume(vertices, faces):
    """Signed volume enclosed by a closed triangulation (positive for outward normals)."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def normalise(points, tets):
    """A peer's output as meccano measures it: referenced points only, elements positively
    oriented when most are negative (NETGEN's and fTetWild's convention; a mesh is flipped as a
    whole, never element by element, so its inverted elements still count).

    points: #P by 3; tets: #T by 4. Returns (points, tets, report, flipped, unused_points).
    Raises ValueError for output that is not a tetrahedral mesh at all.
    """
    points = np.asarray(points, dtype=np.float64)
    tets = np.asarray(tets, dtype=np.int64)
    if points.ndim != 2 or points.shape[1] != 3 or tets.ndim != 2 or tets.shape[1] != 4 or len(tets) == 0:
        raise ValueError(f"not a tetrahedral mesh: points {points.shape}, tets {tets.shape}")
    if tets.min() < 0 or tets.max() >= len(points):
        raise ValueError(f"tetrahedron index out of range (0..{len(points) - 1})")
    used, inverse = np.unique(tets, return_inverse=True)
    unused = len(points) - len(used)
    points, tets = points[used], inverse.reshape(-1, 4)
    rep = quality_report(points, tets, auto_orient=True)
    flipped = bool(rep["orientation_flipped"])
    if flipped:
        tets = tets[:, [0, 2, 1, 3]]
        rep = quality_report(points, tets, auto_orient=False)
    return points, tets, rep, flipped, unused


def surface_check(points, tets, vertices, faces) -> dict:
    """How the mesh's boundary relates to the input surface.

    points/tets: a positively oriented mesh; vertices #V by 3, faces #F by 3: the input.
    Returns a dict: boundary_faces, closed_boundary (every boundary edge in exactly two
    boundary faces, with opposite directions), input_vertices_kept (input vertices that are
    mesh points, matched by exact coordinates), steiner_boundary_nodes (boundary nodes that are
    not input vertices), input_faces_kept (input triangles that are boundary faces),
    surface_kept (the boundary is exactly the input triangulation), volume, input_volume,
    volume_rel_diff."""
    bf = _core.tet_boundary_faces(np.ascontiguousarray(tets, dtype=np.int64))
    directed = np.concatenate([bf[:, [0, 1]], bf[:, [1, 2]], bf[:, [2, 0]]])
    undirected = np.sort(directed, axis=1)
    _, ucount = np.unique(undirected, axis=0, return_counts=True)
    _, dcount = np.unique(directed, axis=0, return_counts=True)
    closed = bool(len(bf) and (ucount == 2).all() and (dcount == 1).all())
    # Input vertex of each mesh point, by exact coordinates (-1: a point the peer made).
    allp = np.concatenate([np.asarray(vertices, dtype=np.float64), points])
    _, key = np.unique(allp, axis=0, return_inverse=True)
    key = key.ravel()
    first = np.full(key.max() + 1, -1, dtype=np.int64)
    first[key[: len(vertices)][::-1]] = np.arange(len(vertices))[::-1]
    input_of_point = first[key[len(vertices):]]
    bnodes = np.unique(bf)
    mapped = input_of_point[bf]
    full = (mapped >= 0).all(axis=1)
    faces_in = {tuple(t) for t in np.sort(np.asarray(faces, dtype=np.int64), axis=1)}
    faces_out = {tuple(t) for t in np.sort(mapped[full], axis=1)}
    kept = len(faces_in & faces_out)
    vol, ivol = float(tet_volumes(points, tets).sum()), enclosed_volume(np.asarray(vertices, float), np.asarray(faces))
    return {
        "boundary_faces": int(len(bf)),
        "closed_boundary": closed,
        "input_vertices_kept": int(len(np.unique(input_of_point[input_of_point >= 0]))),
        "steiner_boundary_nodes": int((input_of_point[bnodes] < 0).sum()),
        "input_faces_kept": int(kept),
        "surface_kept": bool(kept == len(faces_in) and len(bf) == len(faces_in)),
        "volume": vol,
        "input_volume": ivol,
        "volume_rel_diff": abs(vol - ivol) / abs(ivol) if ivol else float("nan"),
    }


def qualities(points, tets):
    """Per-element (q1, q2, q3) (#T by 3) by meccano's metrics."""
    return tet_quality(points, tets)[0]
