"""Trivariate cubic T-splines of a meccano mesh (the paper's Section 5); Rust core
``meccano_core::tspline``.

The meccano mesh carries a volume parameterization: each node's position in the meccano cube
(the ``parametric`` point data ``meccano mesh`` writes) and in the solid. From it: an octree
T-mesh of the cube (split until no leaf holds a node in its interior, 0-balanced), anchors at
its vertices with local knot vectors by ray casting, rational cubic blending functions, control
points interpolating the piecewise-linear volume map, Bezier extraction, the Jacobian at every
element's centre and 4^3 Gauss points, and the repair of non-positive cells (refinement, then
control-point optimisation). Writers: a VTU of VTK Bezier hexahedra (cell type 79) and an
``.npz`` (formats in docs/parts/tspline.md).
"""
from __future__ import annotations

import base64
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _core
from ._core import MeccanoError
from .io import atomic_output, cell_indices, read_meshio


class TSplineInputError(MeccanoError):
    """A mesh the T-spline cannot be built from (no parametric coordinates, wrong shapes)."""


@dataclass
class TSplineResult:
    """data: the arrays of the T-spline (see :func:`tspline`); report: the JSON report."""

    data: dict
    report: dict
    mesh_points: np.ndarray = field(repr=False, default=None)
    mesh_tets: np.ndarray = field(repr=False, default=None)

    @property
    def control_points(self):
        return self.data["control_points"]

    @property
    def param_box(self):
        return self.data["param_box"]

    @property
    def weights(self):
        return self.data["weights"]


def read_meccano_mesh(path):
    """(points, tets, parametric) of a mesh written by ``meccano mesh``."""
    pts, cells = read_meshio(path, error=TSplineInputError, what="a meccano mesh")
    tets = [c for c in cells if c.type == "tetra"]
    if not tets:
        kinds = ", ".join(sorted({c.type for c in cells})) or "none"
        raise TSplineInputError(f"{path}: no tetrahedra in this file (cell types: {kinds})")
    import meshio

    m = meshio.read(path)
    if "parametric" not in m.point_data:
        have = ", ".join(sorted(m.point_data)) or "none"
        raise TSplineInputError(f"{path}: no 'parametric' point data (the nodes' meccano coordinates, written by "
                                f"meccano mesh); point data present: {have}")
    par = np.asarray(m.point_data["parametric"], dtype=np.float64)
    return pts, cell_indices(path, tets, 4, error=TSplineInputError), par


FITS = ("interpolate", "least-squares", "faired")
# The quality optimisation's defaults (the Rust core's): centre scaled Jacobian target, Gauss-Newton steps.
QUALITY_TARGET = float(_core.TSPLINE_QUALITY_TARGET)
QUALITY_STEPS = int(_core.TSPLINE_QUALITY_STEPS)


def tspline(mesh_or_path, parametric=None, tets=None, *, repair: bool = True, max_rounds=None,
            repair_below: float = 0.0, optimise_rounds: int = 10, fit: str = "interpolate",
            refine_fit: float = 0.0, fairing: float = 0.0, fit_tolerance=(0.01, 0.001),
            quality_target: float = QUALITY_TARGET, quality_steps: int = QUALITY_STEPS) -> TSplineResult:
    """The T-spline of a meccano mesh.

    mesh_or_path: a file written by ``meccano mesh`` (any meshio format with the 'parametric'
    point data), a :class:`meccano.MeshResult`, or the physical points (#P by 3) with
    ``parametric`` (#P by 3) and ``tets`` (#T by 4) given.
    repair: refine leaves whose elements have det J <= 0 at a Gauss point (at most
    ``max_rounds`` rounds, default 0 with the quality optimisation, 1 without; also those with
    centre scaled Jacobian below ``repair_below``), then optimise control points (at most
    ``optimise_rounds`` rounds) where refinement and the quality optimisation leave negative elements.
    fit: "interpolate" (phi at each function's Greville point, the paper), "least-squares"
    (the interpolation rows and one row per mesh node, solved by LSMR from the interpolant, so the
    squared error summed over the nodes is at most the interpolant's) or
    "faired" (least squares over the interpolation points and the mesh nodes, each set's mean
    squared error, plus ``fairing`` times the thin-plate energy of the control net; with
    ``fairing=0`` the largest weight whose node errors stay within ``fit_tolerance`` = (max, RMS)
    as fractions of the solid's bounding-box diagonal, found by a search).
    quality_target: the quality optimisation, on by default (target 0.55, 14 steps): after the
    fit and any refinement, at most ``quality_steps`` Gauss-Newton steps on the control points
    lift every element's centre scaled Jacobian towards ``quality_target`` (in (0, 1)), with
    every Gauss point's above 0.05 and the node errors within ``fit_tolerance``
    (docs/parts/tspline.md); 0 switches it off (the paper's interpolant and repair alone).
    refine_fit: in the same rounds, also refine the leaves around mesh nodes whose fit error
    exceeds this fraction of the solid's bounding-box diagonal (0: off).
    Raises :class:`TSplineInputError` for a mesh without parametric coordinates and
    :class:`meccano.MeccanoError` for an inverted parameterization or a meccano that is not one
    cube (genus > 0), before any long work.
    """
    t0 = time.perf_counter()
    if fit not in FITS:
        raise TSplineInputError(f"fit must be one of {', '.join(FITS)}, got {fit!r}")
    if max_rounds is None:
        # The quality optimisation lifts the negative elements itself; a refinement round before
        # it was measured worse on the bunny (5.88 % below 0.5 and the fit lost, against 2.39 %).
        max_rounds = 0 if quality_target > 0 else 1
    for name, v in (("max_rounds", max_rounds), ("optimise_rounds", optimise_rounds)):
        if int(v) != v or v < 0:
            raise TSplineInputError(f"{name} must be a whole number >= 0, got {v!r}")
    if isinstance(quality_steps, bool) or int(quality_steps) != quality_steps or quality_steps < 0:
        raise TSplineInputError(f"quality_steps must be a whole number >= 0, got {quality_steps!r}")
    if not (np.isfinite(quality_target) and 0 <= quality_target < 1):
        raise TSplineInputError(f"quality_target must be in [0, 1) (0: off), got {quality_target!r}")
    for name, v in (("repair_below", repair_below), ("refine_fit", refine_fit), ("fairing", fairing)):
        if not np.isfinite(v) or v < 0:
            raise TSplineInputError(f"{name} must be a finite number >= 0, got {v!r}")
    tol = np.asarray(fit_tolerance, dtype=float).ravel()
    if tol.shape != (2,) or not np.all(np.isfinite(tol)) or np.any(tol <= 0):
        raise TSplineInputError(f"fit_tolerance must be two numbers > 0 (max and RMS node error over the diagonal), got {fit_tolerance!r}")
    if isinstance(mesh_or_path, (str, Path)):
        points, tt, par = read_meccano_mesh(mesh_or_path)
    elif hasattr(mesh_or_path, "parametric") and hasattr(mesh_or_path, "tets"):
        points, tt, par = mesh_or_path.points, mesh_or_path.tets, mesh_or_path.parametric
    else:
        points, tt, par = mesh_or_path, tets, parametric
        if par is None or tt is None:
            raise TSplineInputError("give a meccano mesh (file or MeshResult), or points with parametric= and tets=")
    points = np.ascontiguousarray(points, dtype=np.float64)
    par = np.ascontiguousarray(par, dtype=np.float64)
    tt = np.ascontiguousarray(tt, dtype=np.int64)
    if par.ndim != 2 or par.shape[1] < 3 or par.shape[0] != points.shape[0]:
        raise TSplineInputError(f"parametric coordinates must be #P by 3 with #P = {points.shape[0]}, got shape {par.shape}")
    par = np.ascontiguousarray(par[:, :3])
    t_read = time.perf_counter() - t0
    t1 = time.perf_counter()
    d = _core.tspline_of_mesh(par, points, tt, repair=bool(repair), max_rounds=int(max_rounds),
                              repair_below=float(repair_below), optimise_rounds=int(optimise_rounds),
                              fit=fit, refine_fit=float(refine_fit), fairing=float(fairing),
                              fit_tolerance=(float(tol[0]), float(tol[1])),
                              quality_target=float(quality_target), quality_steps=int(quality_steps))
    t_core = time.perf_counter() - t1
    report = _report(d)
    report["fit"] = fit
    report["refine_fit"] = float(refine_fit)
    report["fairing"] = float(d["fairing"])
    if "quality" in d:
        report["quality"] = dict(d["quality"])
    report["times"] = {"read": t_read, **d["times"], "tspline": t_core}
    return TSplineResult(d, report, points, tt)


def _report(d: dict) -> dict:
    sjc, sjg = d["sj_centre"], d["sj_min"]
    err, diag = d["node_errors"], d["diagonal"]
    rounds = d["rounds"]
    return {
        "cells": int(len(d["leaf_box"])),
        "bezier_elements": int(len(sjc)),
        "anchors": int(len(np.unique(d["anchors"], axis=0))),
        "control_points": int(len(d["anchor_control"])),
        "levels": {str(k): int(v) for k, v in enumerate(np.bincount(d["leaf_level"])) if v},
        "min_scaled_jacobian_centre": float(sjc.min()),
        "mean_scaled_jacobian_centre": float(sjc.mean()),
        "min_scaled_jacobian_gauss": float(sjg.min()),
        "mean_scaled_jacobian_gauss": float(sjg.mean()),
        "negative_cells_before_repair": int(d["negative_before"]),
        "negative_cells_after_refinement": int(d["negative_after_refinement"]),
        "negative_cells": int(d["negative_after"]),
        "optimised_control_points": int(d["optimised_functions"]),
        "pct_sj_below_0.5": float(100.0 * (sjc < 0.5).mean()),
        "pct_sj_below_0.5_gauss": float(100.0 * (sjg < 0.5).mean()),
        "fit_max_abs": float(err.max()),
        "fit_rms_abs": float(np.sqrt(np.mean(err ** 2))),
        "fit_max_rel": float(err.max() / diag),
        "fit_rms_rel": float(np.sqrt(np.mean(err ** 2)) / diag),
        "diagonal": float(diag),
        "interpolation_residual": float(d["residual"]),
        "repair_rounds": [dict(r) for r in rounds],
        "cube_origin": [float(x) for x in d["cube_origin"]],
        "cube_edge": float(d["cube_edge"]),
    }


# VTK's point order of a Lagrange/Bezier hexahedron (vtkHigherOrderHexahedron::PointIndexFromIJK):
# the 8 corners, the 12 edges (interior points along +axis), the 6 faces (-x, +x, -y, +y, -z, +z),
# then the interior, each block in i-fastest order.
def vtk_hex_order(n: int = 3) -> np.ndarray:
    """perm such that VTK point p of the cell is Bezier point perm[p] (index i + (n+1) j + (n+1)^2 k)."""
    def idx(i, j, k):
        return i + (n + 1) * j + (n + 1) ** 2 * k

    out = [idx(0, 0, 0), idx(n, 0, 0), idx(n, n, 0), idx(0, n, 0), idx(0, 0, n), idx(n, 0, n), idx(n, n, n), idx(0, n, n)]
    inner = range(1, n)
    for k in (0, n):  # edges along i and j at k = 0, then k = n
        out += [idx(i, 0, k) for i in inner]
        out += [idx(n, j, k) for j in inner]
        out += [idx(i, n, k) for i in inner]
        out += [idx(0, j, k) for j in inner]
    for (i, j) in ((0, 0), (n, 0), (0, n), (n, n)):  # edges along k
        out += [idx(i, j, k) for k in inner]
    for i in (0, n):
        out += [idx(i, j, k) for k in inner for j in inner]
    for j in (0, n):
        out += [idx(i, j, k) for k in inner for i in inner]
    for k in (0, n):
        out += [idx(i, j, k) for j in inner for i in inner]
    out += [idx(i, j, k) for k in inner for j in inner for i in inner]
    return np.array(out)


def _b64_block(arr: np.ndarray) -> str:
    """A VTK XML binary data block, zlib-compressed (one block, UInt64 header)."""
    raw = np.ascontiguousarray(arr).tobytes()
    comp = zlib.compress(raw, 6)
    header = np.array([1, len(raw), len(raw), len(comp)], dtype=np.uint64).tobytes()
    return base64.b64encode(header).decode() + base64.b64encode(comp).decode()


def write_bezier_vtu(path, result: TSplineResult):
    """Every Bezier element as a VTK rational Bezier hexahedron (type 79, degree 3; points not
    shared), with cell data scaled_jacobian_min, scaled_jacobian_centre, level and
    HigherOrderDegrees, point data RationalWeights. ParaView opens it."""
    d = result.data
    ne = len(d["weights"])
    perm = vtk_hex_order(3)
    pts = d["control_points"][:, perm, :].reshape(-1, 3)
    w = d["weights"][:, perm].reshape(-1)
    conn = np.arange(ne * 64, dtype=np.int64)
    offs = 64 * np.arange(1, ne + 1, dtype=np.int64)
    types = np.full(ne, 79, dtype=np.uint8)
    deg = np.full((ne, 3), 3, dtype=np.int32)

    def arr(name, a, comps=1, vtype=None):
        vtype = vtype or {np.dtype(np.float64): "Float64", np.dtype(np.int64): "Int64", np.dtype(np.int32): "Int32",
                          np.dtype(np.uint8): "UInt8"}[a.dtype]
        return (f'<DataArray type="{vtype}" Name="{name}" NumberOfComponents="{comps}" format="binary">'
                f"{_b64_block(a)}</DataArray>\n")

    xml = ['<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
           'header_type="UInt64" compressor="vtkZLibDataCompressor">\n<UnstructuredGrid>\n',
           f'<Piece NumberOfPoints="{ne * 64}" NumberOfCells="{ne}">\n',
           '<PointData RationalWeights="RationalWeights">\n', arr("RationalWeights", w.astype(np.float64)), "</PointData>\n",
           '<CellData HigherOrderDegrees="HigherOrderDegrees">\n', arr("HigherOrderDegrees", deg, 3),
           arr("scaled_jacobian_min", np.asarray(d["sj_min"], np.float64)),
           arr("scaled_jacobian_centre", np.asarray(d["sj_centre"], np.float64)),
           arr("level", np.asarray(d["level"], np.int64)), "</CellData>\n",
           "<Points>\n", arr("Points", pts.astype(np.float64), 3), "</Points>\n",
           "<Cells>\n", arr("connectivity", conn), arr("offsets", offs), arr("types", types), "</Cells>\n",
           "</Piece>\n</UnstructuredGrid>\n</VTKFile>\n"]
    atomic_output(path, lambda tmp: Path(tmp).write_text("".join(xml)))


def write_npz(path, result: TSplineResult):
    """The .npz export (format in docs/parts/tspline.md)."""
    d = result.data
    arrays = {
        "control_points": d["control_points"], "param_box": d["param_box"], "weights": d["weights"],
        "level": d["level"], "leaf": d["leaf"], "scaled_jacobian_min": d["sj_min"],
        "scaled_jacobian_centre": d["sj_centre"],
        "anchors": d["anchors"], "knots": d["knots"], "anchor_control_points": d["anchor_control"],
        "extraction_offsets": d["ext_offsets"], "extraction_functions": d["ext_funcs"],
        "extraction_operators": d["ext_ops"], "leaf_box": d["leaf_box"], "leaf_level": d["leaf_level"],
        "cube_origin": np.asarray(d["cube_origin"]), "cube_edge": np.asarray(d["cube_edge"]),
    }

    def write(tmp):
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)

    atomic_output(path, write)


def evaluate_bezier(control_points, weights, local):
    """The rational Bezier elements at local coordinates: control_points #C x 64 x 3, weights
    #C x 64, local #C x S x 3 in [0,1] -> #C x S x 3."""
    from math import comb

    t = np.asarray(local, float)
    k = np.arange(4)
    b = [np.array([comb(3, i) for i in k]) * t[..., d, None] ** k * (1 - t[..., d, None]) ** (3 - k) for d in range(3)]
    basis = np.einsum("csi,csj,csk->cskji", b[0], b[1], b[2]).reshape(t.shape[0], t.shape[1], 64)
    wb = basis * weights[:, None, :]
    return np.einsum("csn,cnd->csd", wb, control_points) / wb.sum(-1, keepdims=True)
