"""Polycube meccanos for solids of any genus: the polycube file, its validation, its summary.

The polycube file (JSON) lists unit cubes by the integer coordinates of their minimum corners,
and optionally where the polycube sits in the solid and a map of the surface onto its boundary::

    {
      "cubes":  [[0, 0, 0], [1, 0, 0], ...],   required: face-connected unit cubes, manifold boundary
      "origin": [x, y, z],                      optional: solid-frame position of polycube point (0, 0, 0)
      "edge":   e,                              optional: solid-frame length of a unit cube
      "map":    [[x, y, z], ...]                optional: one polycube-boundary point per surface
                                                vertex, in the order of the surface file
      "rotation": [[...], [...], [...]]         optional: the turn R the map was made in; the solid
                                                is meshed turned by R about its vertex centroid
    }

Without ``origin``/``edge`` the polycube gets the solid's volume and its volume centroid.
The map must be one-to-one onto the polycube's boundary: each triangle's three points in one
planar face (chart) of the boundary, counter-clockwise seen from outside, every chart covered
exactly once; it is proven so with exact predicates before any meshing.

Errors are :class:`PolycubeError` subclasses with a ``kind``: ``PolycubeFileError`` (the file
itself), ``PolycubeNotConnectedError``, ``PolycubeEdgeContactError``,
``PolycubeVertexContactError``, ``PolycubeCavityError``, ``PolycubeGenusError`` (the genus
differs from the surface's), ``PolycubeMapError`` (the map is not one-to-one, or missing).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _core
from .io import atomic_output


class PolycubeError(_core.PolycubeError):
    """A polycube meccano, or a map onto it, that cannot be used. ``kind`` names the defect."""

    @property
    def kind(self) -> str:
        return self.args[1] if len(self.args) > 1 else "bad_file"

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class PolycubeFileError(PolycubeError):
    """The polycube file cannot be read or does not follow the format."""


class PolycubeBadCubesError(PolycubeError):
    """No cube, a repeated cube, or a coordinate out of range."""


class PolycubeNotConnectedError(PolycubeError):
    """The cubes are not face-connected."""


class PolycubeEdgeContactError(PolycubeError):
    """Two cubes touch only along an edge (the boundary is not a manifold)."""


class PolycubeVertexContactError(PolycubeError):
    """Cubes touch only at a vertex (the boundary is not a manifold)."""


class PolycubeCavityError(PolycubeError):
    """The polycube's boundary has several pieces (a cavity)."""


class PolycubeGenusError(PolycubeError):
    """The polycube's genus differs from the surface's."""


class PolycubeMapError(PolycubeError):
    """The given map is not one-to-one onto the polycube's boundary (or there is none)."""


_CLASS = {
    "bad_cubes": PolycubeBadCubesError,
    "not_connected": PolycubeNotConnectedError,
    "edge_contact": PolycubeEdgeContactError,
    "vertex_contact": PolycubeVertexContactError,
    "cavity": PolycubeCavityError,
    "genus": PolycubeGenusError,
    "map_not_one_to_one": PolycubeMapError,
    "no_map": PolycubeMapError,
}


def named(e: _core.PolycubeError) -> PolycubeError:
    """The named Python error for a core polycube error."""
    if isinstance(e, PolycubeError):
        return e
    kind = e.args[1] if len(e.args) > 1 else "bad_cubes"
    return _CLASS.get(kind, PolycubeError)(str(e.args[0]) if e.args else "", kind)


@dataclass
class Polycube:
    """cubes #C by 3 int64 minimum corners; origin, edge the placement (None = default);
    vertex_map #V by 3 float64 or None: each surface vertex's point on the boundary;
    rotation 3 by 3 or None: the turn of the solid (about its vertex centroid) the map is of."""

    cubes: np.ndarray
    origin: np.ndarray | None = None
    edge: float | None = None
    vertex_map: np.ndarray | None = None
    rotation: np.ndarray | None = None

    def summary(self) -> dict:
        """Validates the cubes (named errors) and describes the boundary: genus, charts,
        corners and their valences, arcs, non-convex and holed charts, rectangles."""
        try:
            return dict(_core.polycube_summary(self.cubes))
        except _core.PolycubeError as e:
            raise named(e) from None

    def boundary_mesh(self, n: int = 1):
        """The boundary triangulated with n x n squares per unit square: (points, triangles)."""
        try:
            return _core.polycube_boundary_mesh(self.cubes, int(n))
        except _core.PolycubeError as e:
            raise named(e) from None


def _fail(path, msg):
    return PolycubeFileError(f"{path}: {msg}", "bad_file")


def read_polycube(path) -> Polycube:
    """Reads a polycube file (see the module's documentation); PolycubeFileError if it cannot
    be read or breaks the format. The cubes are validated by :meth:`Polycube.summary`."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError) as e:
        raise _fail(path, f"cannot be read ({e})") from None
    except json.JSONDecodeError as e:
        raise _fail(path, f"not JSON: line {e.lineno}: {e.msg}") from None
    if not isinstance(data, dict) or "cubes" not in data:
        raise _fail(path, 'a polycube file is a JSON object with a "cubes" list')
    unknown = set(data) - {"cubes", "origin", "edge", "map", "rotation"}
    if unknown:
        raise _fail(path, f"unknown keys {sorted(unknown)} (allowed: cubes, origin, edge, map, rotation)")

    def rows(key, kind):
        a = data[key]
        if not isinstance(a, list) or not all(isinstance(r, list) and len(r) == 3 for r in a):
            raise _fail(path, f'"{key}" must be a list of [x, y, z] triples')
        if kind is int and not all(isinstance(x, int) and not isinstance(x, bool) for r in a for x in r):
            raise _fail(path, f'"{key}" must hold integers')
        if kind is float and not all(isinstance(x, (int, float)) and not isinstance(x, bool) for r in a for x in r):
            raise _fail(path, f'"{key}" must hold numbers')
        arr = np.array(a, dtype=np.int64 if kind is int else np.float64).reshape(-1, 3)
        if kind is float and not np.isfinite(arr).all():
            raise _fail(path, f'"{key}" holds a non-finite number')
        return arr

    cubes = rows("cubes", int)
    origin = edge = vmap = None
    if "origin" in data:
        o = data["origin"]
        if not (isinstance(o, list) and len(o) == 3 and all(isinstance(x, (int, float)) for x in o)):
            raise _fail(path, '"origin" must be [x, y, z]')
        origin = np.array(o, dtype=np.float64)
    if "edge" in data:
        edge = data["edge"]
        if not (isinstance(edge, (int, float)) and not isinstance(edge, bool) and np.isfinite(edge) and edge > 0):
            raise _fail(path, f'"edge" must be a positive number, got {edge!r}')
        edge = float(edge)
    if "map" in data:
        vmap = rows("map", float)
    rot = None
    if "rotation" in data:
        rot = rows("rotation", float)
        if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
            raise _fail(path, '"rotation" must be a 3 by 3 rotation matrix')
    return Polycube(cubes, origin, edge, vmap, rot)


def write_polycube(path, pc: Polycube) -> None:
    """Writes a polycube file atomically."""
    data = {"cubes": np.asarray(pc.cubes, dtype=np.int64).tolist()}
    if pc.origin is not None:
        data["origin"] = [float(x) for x in pc.origin]
    if pc.edge is not None:
        data["edge"] = float(pc.edge)
    if pc.vertex_map is not None:
        data["map"] = np.asarray(pc.vertex_map, dtype=np.float64).tolist()
    if pc.rotation is not None:
        data["rotation"] = np.asarray(pc.rotation, dtype=np.float64).tolist()
    atomic_output(path, lambda tmp: Path(tmp).write_text(json.dumps(data)))


def polycube_map_report(vertices, faces, pc: Polycube) -> dict:
    """Validates ``pc.vertex_map`` (one polycube-boundary point per vertex) as a one-to-one map
    of the surface onto the polycube's boundary, with the exact chart checks, and describes it:
    bijective, chart #F, checks per chart, charts, distortion, polycube summary. Named errors."""
    if pc.vertex_map is None:
        raise PolycubeMapError("the polycube has no map of the surface onto its boundary", "no_map")
    try:
        rep = dict(_core.polycube_map_report(np.ascontiguousarray(vertices, dtype=np.float64),
                                             np.ascontiguousarray(faces, dtype=np.int64),
                                             np.asarray(pc.cubes, dtype=np.int64),
                                             np.ascontiguousarray(pc.vertex_map, dtype=np.float64)))
    except _core.PolycubeError as e:
        raise named(e) from None
    rep["polycube"] = dict(rep["polycube"])
    return rep


def plot_charts(path, vertices, faces, pc: Polycube, rep: dict, title: str = ""):
    """The polycube map's charts: the surface coloured by chart (left) and each chart's image
    triangulation in its frame (one panel per chart, outlined by the chart's unit squares)."""
    from .plots import _pyplot, _save

    plt = _pyplot()
    from matplotlib import cm
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    v, f = np.asarray(vertices), np.asarray(faces)
    q = np.asarray(pc.vertex_map)
    chart = np.asarray(rep["chart"])
    charts = rep["charts"]
    k = len(charts)
    cols = int(np.ceil(np.sqrt(k)))
    rows = int(np.ceil(k / cols))
    colours = cm.tab20(np.arange(k) % 20)
    fig = plt.figure(figsize=(5 + 2.6 * cols, max(5, 2.6 * rows)))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.add_collection3d(Poly3DCollection(v[f], facecolors=colours[chart], edgecolors="none"))
    lo, hi = v.min(axis=0), v.max(axis=0)
    c, r = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(c[0] - r, c[0] + r), ax.set_ylim(c[1] - r, c[1] + r), ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_axis_off()
    ax.set_title("surface by chart")
    sub = fig.add_gridspec(rows, 2 * cols)
    for i, (axis, plane, sign, fu, fv, squares, holes) in enumerate(charts):
        a = fig.add_subplot(sub[i // cols, cols + i % cols])
        tri = f[chart == i]
        uv = q[:, [fu, fv]]
        a.triplot(uv[:, 0], uv[:, 1], tri, lw=0.3, color=colours[i] * 0.7)
        a.set_aspect("equal")
        a.set_xticks([]), a.set_yticks([])
        a.set_title(f"{i}: {'+' if sign > 0 else '-'}{'xyz'[axis]}={plane}, {squares} sq" + (f", {holes} hole" if holes else ""),
                    fontsize=7)
    fig.suptitle(title or f"polycube map: {k} charts, bijective {rep['bijective']}")
    return _save(fig, path)


class PolycubeBuildError(PolycubeError):
    """No polycube could be built automatically for this solid (the reason is in the message)."""


def _solid_angle_winding(points, v, f):
    """Generalized winding numbers of points (#P by 3) w.r.t. the closed surface (V, F), by
    Van Oosterom and Strackee's solid angles, in blocks of about 2 million point-triangle pairs."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    out = np.empty(len(points))
    rows = max(1, 2_000_000 // max(1, len(f)))
    for s in range(0, len(points), rows):
        p = points[s:s + rows][:, None, :]
        x, y, z = a[None] - p, b[None] - p, c[None] - p
        lx, ly, lz = (np.linalg.norm(t, axis=2) for t in (x, y, z))
        det = np.einsum("pfk,pfk->pf", x, np.cross(y, z))
        den = (lx * ly * lz + np.einsum("pfk,pfk->pf", x, y) * lz + np.einsum("pfk,pfk->pf", y, z) * lx
               + np.einsum("pfk,pfk->pf", z, x) * ly)
        out[s:s + rows] = (2 * np.arctan2(det, den)).sum(axis=1) / (4 * np.pi)
    return out


def build_polycube(vertices, faces, plane_tolerance: float = 1e-9, choose: str = "first") -> tuple[Polycube, dict]:
    """A polycube and a one-to-one map of the surface onto its boundary, built automatically.

    A solid whose every triangle is normal to an axis (plates with square holes, unions of
    boxes) takes the exact route below; any other goes to :func:`build_curved_polycube`, with
    ``choose`` (its CHOICES).

    The degenerate case of the axis-labelling route: each triangle is labelled by its normal's
    axis and side; the planes of the labelled triangles, per axis, are the grid of the polycube;
    the cubes are the grid cells whose centres the surface
    winds around once; each vertex maps to the polycube by the piecewise-linear compression of
    its coordinates onto the grid. An interval between planes gets round(width / h) cubes (h the
    thinnest interval, at least one), so the cubes stand for near-cubic cells. The map then goes
    through the exact chart validation.

    vertices #V by 3, faces #F by 3 (closed, outward). Returns (Polycube with vertex_map, info).
    Raises PolycubeBuildError (why the polycube or its map failed).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    diag = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    tol = plane_tolerance * diag
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    axis = np.abs(n).argmax(axis=1)
    off = 1.0 - np.abs(n[np.arange(len(f)), axis])
    if (off > 1e-9).any():
        return build_curved_polycube(v, f, choose=choose)
    planes = []
    for k in range(3):
        coords = v[f[axis == k]][:, :, k]
        if (np.ptp(coords, axis=1) > tol).any():
            raise PolycubeBuildError(f"a triangle normal to {'xyz'[k]} is not flat along {'xyz'[k]}", "not_axis_aligned")
        vals = np.sort(coords[:, 0])
        merged = [vals[0]]
        for x in vals[1:]:
            if x - merged[-1] > tol:
                merged.append(x)
        planes.append(np.array(merged))
    # Each interval between consecutive planes gets about width / h cubes (h the thinnest
    # interval), so the cubes stand for near-cubic cells of the solid.
    widths = [np.diff(p) for p in planes]
    h = min(w.min() for w in widths)
    counts = [np.maximum(1, np.round(w / h)).astype(np.int64) for w in widths]
    starts = [np.r_[0, np.cumsum(c)] for c in counts]
    # Vertices by the piecewise-linear compression; coordinates on a plane snap to its integer.
    q = np.empty_like(v)
    for k in range(3):
        p, c, st = planes[k], counts[k], starts[k]
        x = v[:, k]
        i = np.clip(np.searchsorted(p, x) - 1, 0, len(p) - 2)
        q[:, k] = st[i] + c[i] * (x - p[i]) / (p[i + 1] - p[i])
        near = np.abs(x[:, None] - p[None, :]).argmin(axis=1)
        snap = np.abs(x - p[near]) <= tol
        q[snap, k] = st[near[snap]]
    # Grid cells whose centre the surface winds around once, each split into its cubes.
    idx = np.stack(np.meshgrid(*[np.arange(len(p) - 1) for p in planes], indexing="ij"), axis=-1).reshape(-1, 3)
    centres = np.stack([(planes[k][idx[:, k]] + planes[k][idx[:, k] + 1]) / 2 for k in range(3)], axis=1)
    w = _solid_angle_winding(centres, v, f)
    cubes = []
    for cell in idx[w > 0.5]:
        ranges = [np.arange(starts[k][cell[k]], starts[k][cell[k] + 1]) for k in range(3)]
        cubes.append(np.stack(np.meshgrid(*ranges, indexing="ij"), axis=-1).reshape(-1, 3))
    if not cubes:
        raise PolycubeBuildError("no grid cell lies inside the surface", "map_not_one_to_one")
    cubes = np.concatenate(cubes)
    pc = Polycube(cubes.astype(np.int64), vertex_map=q)
    try:
        rep = polycube_map_report(v, f, pc)
    except PolycubeError as e:
        raise PolycubeBuildError(f"the axis-aligned polycube ({len(cubes)} cubes) does not fit the surface: {e}",
                                 e.kind) from None
    return pc, rep


#: Smoothness weights tried in turn (the notes' measured range): the smallest that gives a valid
#: polycube keeps the faces closest to the surface's normals.
BETAS = (1.0, 3.0, 8.0, 16.0)


#: Grid of the solid's own frame, in units of its diagonal: the Rust mesher's (geometry/frame.rs).
FRAME_GRID = 2.0 ** -32


def own_frame(v):
    """v (#V by 3) relative to its bounding box's centre, in units of its diagonal, rounded to
    FRAME_GRID, as the Rust mesher works: the build's steps (the alignment search, the graph cut,
    the face fit) then give the same polycube and map for a moved or rescaled copy of the solid,
    and coordinates far from the origin lose no precision. A turn R found here is the same turn
    of the user's solid (the frame only moves and scales it)."""
    lo, hi = v.min(axis=0), v.max(axis=0)
    scale = float(np.linalg.norm(hi - lo))
    if not (scale > 0 and np.isfinite(scale)):
        return v
    return np.round((v - (0.5 * lo + 0.5 * hi)) / scale / FRAME_GRID) * FRAME_GRID


#: Depth weights (lambda of ``polycube_levels``) the depth-level labelling is tried with: a
#: doubling ladder, each a candidate, so that no one value is chosen for one solid.
DEPTH_WEIGHTS = (1.0, 2.0, 4.0)

#: How the build chooses among the labellings that give a valid map: "least_distorted" builds
#: every candidate (plain and depth-level labels, each smoothing and depth weight) and keeps the
#: map of least mean sigma1/sigma2; "first" keeps the first plain labelling's, in the order of
#: the smoothing weights.
CHOICES = ("first", "least_distorted")


def build_curved_polycube(vertices, faces, betas=BETAS, depth_weights=DEPTH_WEIGHTS,
                          choose: str = "first") -> tuple[Polycube, dict]:
    """A polycube and a one-to-one map for a curved solid of any genus, by the axis-labelling route
    (``meccano.polycube_label``, ``meccano.polycube_levels``, ``meccano.polycube_fit``): the solid
    turned to the axes, its triangles labelled by the six axis directions with a graph cut and
    repaired, the chart layout read off, face positions fitted in order, the polycube built on an
    integer grid and checked for self-overlap and genus, then the map (corners, arcs by arc
    length, rectangle cuts, one mean value solve), proven one-to-one by the exact chart validation.

    The candidates are the plain labelling at each smoothing weight in ``betas`` and, when some
    direction's flat faces lie at two depths, the depth-level labelling at each depth weight in
    ``depth_weights`` and each smoothing weight from the smallest at which a plain labelling was
    valid. ``choose`` (see CHOICES) says which valid one is kept. The map's mean distortion
    ranked the layouts as their meshes' quality on the five curved benchmark solids, but not on
    the made hub and arm of the tests, and the rocker arm's least distorted layout has the larger
    surface error (docs/parts/polycube.md), so "first" is the default. The other orientation
    (the input's own, when the alignment turned the solid) is tried only when the first gives
    none.

    Returns (Polycube with vertex_map, report); the report's ``rotation`` is the turn R (3 by 3)
    applied to the solid (about its vertex centroid) before labelling; the map is of the turned
    solid; ``beta``, ``depth_weight`` (None: plain labels) and ``candidates`` (the valid ones'
    (beta, depth weight, charts, mean distortion)) say what was chosen among what. Raises
    PolycubeBuildError listing why each candidate failed.

    BLAS runs single-threaded meanwhile: its matrices here are small (the face fit's, the cuts'
    2 by 2 solves), and a threaded OpenBLAS on a busy machine made the trefoil tube's build
    0.30-1.32 s of CPU (0.77-3.36 s wall) against 0.18 s (0.46 s) single-threaded, measured."""
    from threadpoolctl import threadpool_limits

    if choose not in CHOICES:
        raise ValueError(f"choose must be one of {CHOICES}, got {choose!r}")
    with threadpool_limits(limits=1, user_api="blas"):
        return _build_curved(vertices, faces, betas, depth_weights if choose == "least_distorted" else (), choose)


#: Sweeps of the depth-level cut (twelve labels at most, so a sweep is up to twelve max-flows),
#: and one sweep of its repair's hard cut (after the greedy parting, which already leaves no
#: opposite labels touching). Each cut is one candidate among several, scored by its map, so it
#: need not be run to convergence: on the rocker arm two sweeps gave the same least distorted
#: layout as six (the toroid, beta 16, lambda 2) and two more valid candidates (beta 8, lambda 1
#: and 2, which six sweeps left invalid), at 0.5-0.9 of the CPU.
LEVEL_SWEEPS = 2


def _labelling(va, f, adj, beta, terms):
    """One candidate's repaired direction labels and None, or None and why there are none.

    Plain labels (terms None): one sweep of the cut first; a candidate whose one-sweep
    labelling, repaired, has no valid layout is given up (the rocker arm's plain beta 1 and 3:
    12 max-flows of its 42). Otherwise the cut goes on from there to convergence: the labels of
    one uninterrupted cut, except that a first sweep gaining under 0.1 % (which would end that
    cut) is followed by one more (the double torus's: the same labels). Depth-level labels
    (terms of ``polycube_levels.level_terms``): LEVEL_SWEEPS sweeps, no probe."""
    from . import polycube_label as lab

    if terms is not None:
        labels, _ = lab.label(va, f, beta, adj, sweeps=LEVEL_SWEEPS, terms=terms, hard_sweeps=1)
        return labels, None
    probe, cut = lab.label(va, f, beta, adj, sweeps=1)
    try:
        lab.analyse(probe, f, adj, len(va))
    except lab.LayoutError as e:
        return None, e
    labels, _ = lab.label(va, f, beta, adj, start=cut)
    return labels, None


def _candidate_map(va, f, adj, area, labels, genus):
    """The polycube of a labelling and its validated map; LayoutError or PolycubeError says why
    there is none."""
    from . import polycube_fit as fit
    from . import polycube_label as lab

    lay = lab.analyse(labels, f, adj, len(va))
    pos, delta = fit.face_positions(lay, va, f, area)
    plane, size = fit.grid(lay, pos, delta)
    cpts = fit.corner_points(lay, plane)
    polys = fit.face_polygons(lay, cpts)
    cubes = fit.cubes_of(lay, plane, polys, size)
    if len(cubes) == 0:
        raise lab.LayoutError("the faces enclose no cube")
    pc = Polycube(cubes)
    summ = pc.summary()
    if summ["genus"] != genus:
        raise lab.LayoutError(f"the polycube has genus {summ['genus']}, the surface {genus}")
    if summ["charts"] != len(lay.chart_label):
        raise lab.LayoutError(f"the polycube has {summ['charts']} faces, the labelling {len(lay.chart_label)} charts")
    try:
        pc.vertex_map = fit.vertex_map(lay, va, f, plane, cpts, polys)
        rep = polycube_map_report(va, f, pc)
    except (lab.LayoutError, PolycubeError):
        pc.vertex_map = fit.vertex_map(lay, va, f, plane, cpts, polys, keep_off=True)
        rep = polycube_map_report(va, f, pc)
    return pc, rep


def _first_valid(va, f, adj, area, betas, genus, side, why):
    """The plain labelling at each beta in turn; (pc, rep, beta, None) of the first valid map, or
    None (each failure appended to why)."""
    from . import polycube_label as lab

    for beta in betas:
        labels, err = _labelling(va, f, adj, beta, None)
        try:
            if err is not None:
                raise err
            pc, rep = _candidate_map(va, f, adj, area, labels, genus)
        except (lab.LayoutError, PolycubeError) as e:
            why.append(f"{side} orientation, beta {beta:g}: {e}")
            continue
        return pc, rep, beta, None
    return None


def _least_distorted(va, f, adj, n, area, levels, betas, weights, genus, side, why):
    """Every candidate: the plain labelling at each beta and, from the smallest beta at which a
    plain labelling was valid (twice the labels make more charts, which need at least that much
    smoothing: the rocker arm's levels at beta 1 and 3 gave 8 candidates, none valid), the
    depth-level labelling at each beta and depth weight. Returns ((pc, rep, beta, weight) of the
    least mean distortion or None, the valid ones [(beta, weight, charts, distortion)] in the
    order beta, then plain, then the depth weights); failures are appended to why."""
    from . import polycube_label as lab
    from . import polycube_levels as lev

    def labelling(beta, weight):
        terms = None if weight is None else lev.level_terms(va, f, n, area, levels, weight)
        return _labelling(va, f, adj, beta, terms)

    # Labelled in one process: two forked workers were slower on the shared 2-core machine (rocker arm 15.0-15.2 s wall
    # against 13.8-14.1 s, the same results).
    got = {(b, None): labelling(b, None) for b in betas}
    maps = {}

    def mapped(key):
        labels, err = got[key]
        try:
            if err is not None:
                raise err
            maps[key] = _candidate_map(va, f, adj, area, labels, genus)
        except (lab.LayoutError, PolycubeError) as e:
            maps[key] = e
        return maps[key]

    first = next((i for i, b in enumerate(betas) if not isinstance(mapped((b, None)), Exception)), len(betas))
    got.update({(b, w): labelling(b, w) for b in betas[first:] for w in weights[1:]})
    seen, valid, best = set(), [], None
    for key in [(b, w) for b in betas for w in weights if (b, w) in got]:
        beta, weight = key
        where = f"{side} orientation, beta {beta:g}{'' if weight is None else f', depth weight {weight:g}'}"
        labels, err = got[key]
        if err is None:
            k = labels.tobytes()
            if k in seen:  # the same layout as an earlier candidate's, so the same map
                continue
            seen.add(k)
        res = maps[key] if key in maps else mapped(key)
        if isinstance(res, Exception):
            why.append(f"{where}: {res}")
            continue
        pc, rep = res
        sigma = rep["mean_conformal_distortion"]
        valid.append((beta, weight, len(rep["charts"]), sigma))
        if best is None or sigma < best[1]["mean_conformal_distortion"]:
            best = (pc, rep, beta, weight)
    return best, valid


def _build_curved(vertices, faces, betas, depth_weights, choose) -> tuple[Polycube, dict]:
    import time

    from . import polycube_label as lab
    from . import polycube_levels as lev

    t0 = time.perf_counter()
    v = own_frame(np.asarray(vertices, dtype=np.float64))
    f = np.asarray(faces, dtype=np.int64)
    genus = (2 - (len(v) - len(f) * 3 // 2 + len(f))) // 2
    rot, cost, cost0 = lab.align_rotation(v, f)
    turns = [rot] if np.array_equal(rot, np.eye(3)) else [rot, np.eye(3)]  # the input's own turn second
    why = []
    for rot in turns:
        va = (v - v.mean(axis=0)) @ rot.T
        adj = lab.adjacency(va, f)
        n, area = lab.normals_areas(va, f)
        levels = lev.depth_levels(va, f, n, area) if depth_weights else [None]
        weights = [None] + (list(depth_weights) if any(x is not None for x in levels) else [])
        side = 'input' if np.array_equal(rot, np.eye(3)) else 'turned'
        if choose == "first":
            best = _first_valid(va, f, adj, area, betas, genus, side, why)
        else:
            best, valid = _least_distorted(va, f, adj, n, area, levels, betas, weights, genus, side, why)
        if best is not None:
            break
    else:
        raise PolycubeBuildError("no automatic polycube for this solid: " + "; ".join(why), "no_valid_labelling")
    pc, rep, beta, weight = best
    pc.rotation = rot
    rep.update(rotation=rot.tolist(), beta=beta, depth_weight=weight,
               candidates=[(beta, None, len(rep["charts"]), rep["mean_conformal_distortion"])] if choose == "first" else valid,
               alignment_cost=cost if rot is turns[0] else cost0, input_alignment_cost=cost0,
               build_s=time.perf_counter() - t0)
    return pc, rep
