"""Pictures of meshes, in the paper's forms: cumulative quality curves (Fig. 5), minimum
qualities per mesh (Fig. 4), a cross-section (Fig. 2d) and a view of the boundary surface.
Every function writes one PNG atomically and returns its path."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .io import atomic_output


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path):
    plt = _pyplot()
    atomic_output(path, lambda tmp: fig.savefig(tmp, dpi=130, bbox_inches="tight", format="png"))
    plt.close(fig)
    return Path(path)


def quality_curves(path, meshes: dict, title: str = ""):
    """Cumulative frequency of q1 and q2 (Fig. 5): for x in (0, 1], the percentage of elements
    with quality below x. ``meshes`` maps a label to an #T by 3 array of (q1, q2, q3)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    x = np.linspace(0.0, 1.0, 201)
    for ax, col, name in zip(axes, (1, 0), ("condition number (q2)", "mean ratio (q1)")):
        for label, q in meshes.items():
            v = np.sort(np.asarray(q)[:, col])
            pct = 100.0 * np.searchsorted(v, x, side="left") / max(1, len(v))
            ax.plot(x, np.maximum(pct, 1e-3), label=f"{label} ({len(v)} tets)")
        ax.set_xlim(0.1, 1.0)
        ax.set_yscale("log")
        ax.set_ylim(1e-3, 100.0)
        ax.set_xlabel(f"quality {name}")
        ax.set_ylabel("% of elements with quality < x")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def minimum_qualities(path, rows: dict, title: str = ""):
    """Minimum q1, q2 (left axis) and q3 in degrees (right axis) per mesh (Fig. 4).
    ``rows`` maps a label to a report dict with q1/q2/q3 'min'."""
    plt = _pyplot()
    labels = list(rows)
    fig, ax = plt.subplots(figsize=(max(6, 0.9 * len(labels) + 3), 4.2))
    pos = np.arange(len(labels))
    ax.plot(pos, [rows[k]["q1"]["min"] for k in labels], "o-", label="min q1")
    ax.plot(pos, [rows[k]["q2"]["min"] for k in labels], "s-", label="min q2")
    ax.set_ylabel("min q1, q2")
    ax2 = ax.twinx()
    ax2.plot(pos, [rows[k]["q3"]["min"] for k in labels], "^--", color="tab:green", label="min q3 (deg)")
    ax2.set_ylabel("min dihedral angle (deg)")
    ax.set_xticks(pos)
    ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=8)
    ax.grid(True, alpha=0.3)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8)
    if title:
        ax.set_title(title)
    return _save(fig, path)


def _plane_sections(points, tets, axis: int, level: float):
    """Intersection polygons of the tetrahedra with the plane x[axis] = level, as a list of
    (k by 2) arrays in the plane's two other coordinates, and the index of each tet cut."""
    p = points[tets]  # (T, 4, 3)
    d = p[:, :, axis] - level
    # A point on the plane counts as above it, so elements with a face in the plane are drawn once.
    cut = (d.min(axis=1) < 0) & (d.max(axis=1) >= 0)
    ids = np.nonzero(cut)[0]
    others = [k for k in range(3) if k != axis]
    polys = []
    edges = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    for t in ids:
        pts = []
        for a, b in edges:
            da, db = d[t, a], d[t, b]
            if (da < 0) != (db < 0):
                s = da / (da - db)
                pts.append(p[t, a] + s * (p[t, b] - p[t, a]))
        q = np.array(pts)[:, others]
        c = q.mean(axis=0)
        order = np.argsort(np.arctan2(q[:, 1] - c[1], q[:, 0] - c[0]))
        polys.append(q[order])
    return polys, ids


def cross_section(path, points, tets, q1=None, axis: int = 2, level=None, title: str = ""):
    """The mesh cut by the plane x[axis] = level (default: the middle of the bounding box), each
    cut element drawn as its section polygon and coloured by q1 (Fig. 2d)."""
    from matplotlib.collections import PolyCollection

    plt = _pyplot()
    points = np.asarray(points, dtype=float)
    tets = np.asarray(tets)
    if level is None:
        level = 0.5 * (points[:, axis].min() + points[:, axis].max())
    polys, ids = _plane_sections(points, tets, axis, level)
    fig, ax = plt.subplots(figsize=(7, 7))
    coll = PolyCollection(polys, edgecolors="k", linewidths=0.15)
    if q1 is not None and len(ids):
        coll.set_array(np.asarray(q1)[ids])
        coll.set_cmap("viridis")
        coll.set_clim(0.0, 1.0)
        fig.colorbar(coll, ax=ax, shrink=0.7, label="q1 (mean ratio)")
    else:
        coll.set_facecolor("lightsteelblue")
    ax.add_collection(coll)
    ax.autoscale_view()
    ax.set_aspect("equal")
    names = "xyz"
    ax.set_title(title or f"cross-section {names[axis]} = {level:.4g} ({len(ids)} elements cut)")
    return _save(fig, path)


def boundary_view(path, points, faces, title: str = "", elev: float = 20.0, azim: float = -60.0):
    """A shaded view of a triangle surface (the mesh's boundary)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    plt = _pyplot()
    points = np.asarray(points, dtype=float)
    faces = np.asarray(faces)
    tri = points[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    e, a = np.radians(elev), np.radians(azim)
    light = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    shade = 0.25 + 0.75 * np.clip(n @ light, 0, 1)
    fig = plt.figure(figsize=(7, 7))
    ax = fig.add_subplot(projection="3d")
    coll = Poly3DCollection(tri, facecolors=np.outer(shade, [0.75, 0.8, 0.9]), edgecolors=(0, 0, 0, 0.25), linewidths=0.05)
    ax.add_collection3d(coll)
    lo, hi = points.min(axis=0), points.max(axis=0)
    c, r = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.view_init(elev, azim)
    ax.set_axis_off()
    # The default 3-D box leaves the solid in the middle third of the picture.
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.94)
    try:
        ax.set_box_aspect((1, 1, 1), zoom=1.3)
    except TypeError:  # matplotlib < 3.6 has no zoom
        pass
    if title:
        ax.set_title(title)
    return _save(fig, path)
