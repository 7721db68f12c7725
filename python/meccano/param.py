"""The one-to-one map of a closed genus-0 surface onto the boundary of a cube, and its inverse Pi.

Construction (Rust core, ``meccano_core::param``): a conformal spherical image decides six
patches with the cube's face connectivity, each patch is mapped onto its square face by
Floater's mean value coordinates, and the image is proven one-to-one with exact predicates
before it is returned; a map that cannot be made one-to-one raises ``MeccanoError``.
"""
from __future__ import annotations

import numpy as np

from . import _core

FACE_NAMES = ("-x", "+x", "-y", "+y", "-z", "+z")


class CubeMap:
    """A validated bijection between a surface and the boundary of the cube
    ``origin + edge * [0, 1]^3``.

    The map is piecewise linear on ``triangles`` (the input triangles, some split at edge
    midpoints so that no patch edge joins two points of one square side); ``vertices[:n_input]``
    are the input vertices.
    """

    def __init__(self, core):
        self._core = core
        self.origin = np.asarray(core.origin)
        self.edge = float(core.edge)
        self.n_input = int(core.n_input)
        self.vertices = core.vertices()
        self.triangles = core.triangles()
        self.parents = core.parents()
        self.labels = core.labels()
        self.cube_points = core.cube_points()
        self.unit_points = core.unit_points()
        self.corners = np.asarray(core.corners())

    @property
    def vertex_cube_points(self) -> np.ndarray:
        """Cube-boundary position of each input vertex (#V by 3, user coordinates)."""
        return self.cube_points[: self.n_input]

    def pi(self, points):
        """Pi: points on the cube boundary (#P by 3) -> (surface points #P by 3, input triangle
        ids #P). Points off the boundary (beyond 1e-9 edge lengths) raise MeccanoError."""
        return self._core.pi(np.ascontiguousarray(points, dtype=np.float64))

    def is_bijective(self) -> bool:
        return bool(self._core.is_bijective())

    def checks(self) -> list:
        """Exact validation per patch (flipped / degenerate triangles, boundary winding, area)."""
        return self._core.checks()

    def distortion(self) -> dict:
        """Area ratio and conformal distortion: {'patches': [6 dicts], 'overall': dict}."""
        d = self._core.distortion()
        for x in d[:6]:
            x["name"] = FACE_NAMES[x["face"]]
        return {"patches": d[:6], "overall": d[6]}

    def stats(self) -> dict:
        return self._core.stats()

    def report(self) -> dict:
        """Everything the CLI prints: sizes, validation, distortion, construction stats."""
        return {
            "vertices": int(self.n_input),
            "refined_vertices": int(len(self.vertices)),
            "triangles": int(len(self.triangles)),
            "bijective": self.is_bijective(),
            "cube": {"origin": self.origin.tolist(), "edge": self.edge},
            "checks": self.checks(),
            "distortion": self.distortion(),
            "stats": self.stats(),
        }


def cube_map(vertices, triangles, center=None, edge=None) -> CubeMap:
    """Map a closed, manifold, outward-oriented genus-0 surface onto a cube's boundary.

    vertices: #V by 3 float; triangles: #F by 3 int.
    center, edge: the cube (default: centred at the solid's volume centroid, with its volume).
    """
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(triangles, dtype=np.int64)
    c = None if center is None else [float(x) for x in center]
    e = None if edge is None else float(edge)
    return CubeMap(_core.cube_map(v, f, c, e))


def format_distortion_table(rep: dict) -> str:
    """Text table of the distortion report (one row per patch, then overall)."""
    lines = [f"{'patch':>7} {'tris':>7} {'area%':>6} {'area ratio q01':>15} {'q50':>7} {'q99':>7} "
             f"{'conf q50':>9} {'q99':>7} {'max':>9}"]
    rows = rep["patches"] + [dict(rep["overall"], name="all")]
    for x in rows:
        a, c = x["area_ratio"], x["conformal"]
        lines.append(f"{x['name']:>7} {x['triangles']:>7} {100 * x['area_fraction']:>6.1f} {a['q01']:>15.3e} "
                     f"{a['q50']:>7.3f} {a['q99']:>7.2f} {c['q50']:>9.3f} {c['q99']:>7.2f} {c['max']:>9.3g}")
    return "\n".join(lines)


def _cross_offsets():
    # Unfolded cube (cross): +z in the middle, -x left, +x right, -y below, +y above, -z far right.
    return {5: (1, 1), 0: (0, 1), 1: (2, 1), 2: (1, 0), 3: (1, 2), 4: (3, 1)}


def plot_unfolded(cmap: CubeMap, path, title: str = "", dpi: int = 150):
    """Write a PNG of the six faces unfolded (cross layout) with the image triangulation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    from .io import atomic_output

    frames = {0: (2, 1), 1: (1, 2), 2: (0, 2), 3: (2, 0), 4: (1, 0), 5: (0, 1)}  # (u, v) axes per face
    off = _cross_offsets()
    fig, ax = plt.subplots(figsize=(12, 9))
    colors = plt.cm.tab10(np.arange(6))
    uvw = cmap.unit_points
    for face in range(6):
        tris = cmap.triangles[cmap.labels == face]
        u, v = frames[face]
        st = np.stack([uvw[:, u], uvw[:, v]], axis=1)
        ox, oy = off[face]
        edges = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
        edges = np.unique(np.sort(edges, axis=1), axis=0)
        segs = st[edges] + np.array([ox, oy])
        ax.add_collection(LineCollection(segs, linewidths=0.15, colors=[colors[face]]))
        ax.add_patch(plt.Rectangle((ox, oy), 1, 1, fill=False, lw=1.2, color="k"))
        ax.text(ox + 0.02, oy + 0.93, FACE_NAMES[face], fontsize=12, weight="bold")
    ax.set_xlim(-0.05, 4.05)
    ax.set_ylim(-0.05, 3.05)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title or "cube map (unfolded faces)")
    # Each face is drawn in its own right-handed frame, seen from outside the cube.
    atomic_output(path, lambda tmp: fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format="png"))
    plt.close(fig)
