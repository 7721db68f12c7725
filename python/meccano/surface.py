"""Surface intake: read a closed triangle surface, clean it, check it, optionally fill its holes.

The work is done in the Rust core (``meccano_core::surface``); this module reads files, picks the
exception that fits a report, and formats reports. Every later stage (the mesher) takes its
surface through :func:`read_surface` or :func:`check_surface`, so it rejects exactly what
``meccano check`` rejects, with the same message.

Indices in reports are 0-based. Before hole filling they are the input's (the file's vertex and
triangle order; in an OBJ file vertex i is the (i+1)-th ``v`` line); after hole filling they are
those of the returned surface.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _core
from ._core import MeccanoError
from .io import MeshReadError, atomic_output, cell_indices, read_meshio

SURFACE_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".vtk", ".vtu")
DEFAULT_MERGE_TOLERANCE = 1e-7


# --- errors ---------------------------------------------------------------------------------

class SurfaceReadError(MeshReadError):
    """A file could not be read as a triangle surface (missing, malformed, wrong cell types)."""


class SurfaceError(MeccanoError):
    """A surface that was read but is not valid for the meccano method.

    ``report`` is the full intake report (dict), ``defects`` its list of defects, each a dict with
    ``kind``, ``message``, ``vertices``, ``faces`` and ``positions``.
    """

    def __init__(self, message: str, report: dict):
        super().__init__(message)
        self.report = report
        self.defects = report.get("defects", [])


class InvalidSurfaceDataError(SurfaceError):
    """Empty input, NaN/Inf coordinates, indices out of range or zero-area triangles."""


class NonManifoldSurfaceError(SurfaceError):
    """Non-manifold edges or vertices, or a non-orientable surface."""


class OpenSurfaceError(SurfaceError):
    """The surface has holes (boundary loops); ``fill_holes=True`` closes them."""


class DisconnectedSurfaceError(SurfaceError):
    """The surface has more than one connected piece."""


class SelfIntersectingSurfaceError(SurfaceError):
    """Two or more triangles cross or touch."""


class GenusError(SurfaceError):
    """Genus > 0 where the cube meccano is needed (the cube map, ``meccano param``); not a
    defect of the surface, which :func:`meccano.mesh` meshes on a polycube."""

    @property
    def genus(self) -> int:
        return self.report.get("genus")


class SurfaceRepairError(SurfaceError):
    """A requested repair (hole filling) could not be carried out."""


# Most fundamental first: the class of the first kind present is raised.
_ERROR_OF_KIND = [
    ("empty", InvalidSurfaceDataError),
    ("non_finite", InvalidSurfaceDataError),
    ("index_out_of_range", InvalidSurfaceDataError),
    ("repair_failed", SurfaceRepairError),
    ("non_manifold_edge", NonManifoldSurfaceError),
    ("non_manifold_vertex", NonManifoldSurfaceError),
    ("non_orientable", NonManifoldSurfaceError),
    ("degenerate_triangle", InvalidSurfaceDataError),
    ("boundary_loop", OpenSurfaceError),
    ("components", DisconnectedSurfaceError),
    ("self_intersection", SelfIntersectingSurfaceError),
]

_LABEL = {
    "empty": "empty surface",
    "non_finite": "non-finite coordinates",
    "index_out_of_range": "indices out of range",
    "repair_failed": "repair failed",
    "non_manifold_edge": "non-manifold edges",
    "non_manifold_vertex": "non-manifold vertices",
    "non_orientable": "non-orientable",
    "degenerate_triangle": "zero-area triangles",
    "boundary_loop": "open boundary loops (holes)",
    "components": "several connected components",
    "self_intersection": "self-intersecting triangle pairs",
}


def surface_error(report: dict, source: str = "") -> SurfaceError:
    """The exception for a report with defects (the class follows the most fundamental defect)."""
    kinds = {d["kind"] for d in report["defects"]}
    cls = next((c for k, c in _ERROR_OF_KIND if k in kinds), SurfaceError)
    prefix = f"{source}: " if source else ""
    return cls(prefix + "not a valid surface for the meccano method:\n" + format_defects(report), report)


# --- the surface ----------------------------------------------------------------------------

@dataclass
class Surface:
    """A cleaned, outward-oriented triangle surface and its intake report.

    vertices: #V by 3 float64; faces: #F by 3 int64 (0-based, right-hand normals point out);
    input_vertex: #V int64, the input index of each vertex (-1 for vertices made by hole filling);
    report: dict (see :func:`format_report`).
    """

    vertices: np.ndarray
    faces: np.ndarray
    input_vertex: np.ndarray
    report: dict
    source: str = ""
    quads_split: int = field(default=0)

    @property
    def valid(self) -> bool:
        return not self.report["defects"]

    @property
    def genus(self):
        return self.report["genus"]

    def require_genus_0(self, what: str = "the cube meccano") -> None:
        """Raises :class:`GenusError` for genus > 0, where ``what`` needs a single cube."""
        g = self.genus
        if g:
            s = "" if g == 1 else "s"
            raise GenusError(f"{self.source + ': ' if self.source else ''}genus {g} ({g} handle{s} or through-hole{s}): "
                             f"{what} needs genus 0; meccano mesh meshes this solid on a polycube", self.report)


def check_surface(vertices, faces, *, merge_tolerance: float = DEFAULT_MERGE_TOLERANCE,
                  fill_holes: bool = False, self_intersections: bool = True, strict: bool = True,
                  source: str = "") -> Surface:
    """Surface intake on arrays.

    vertices: #V by 3 float; faces: #F by 3 int (0-based).
    merge_tolerance: vertices closer than this times the bounding-box diagonal are merged.
    fill_holes: close every hole with a refined, faired patch (an explicit repair).
    self_intersections: run the (exact) self-intersection test.
    strict: raise the matching :class:`SurfaceError` subclass when the surface has defects;
    with strict=False the surface (cleaned and oriented as far as possible) is returned anyway.
    """
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise InvalidSurfaceDataError(f"vertices must be an N by 3 array, got shape {v.shape}", _empty_report())
    if f.size == 0:
        f = np.zeros((0, 3), dtype=np.int64)
    if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
        raise InvalidSurfaceDataError(f"faces must be an N by 3 integer array, got {f.dtype} of shape {f.shape}",
                                      _empty_report())
    if f.dtype == np.uint64 and f.size and f.max() > np.iinfo(np.int64).max:
        f = np.minimum(f, np.iinfo(np.int64).max)
    f = np.ascontiguousarray(f, dtype=np.int64)
    V, F, input_vertex, report = _core.intake(v, f, float(merge_tolerance), bool(self_intersections),
                                              bool(fill_holes))
    surf = Surface(V, F, input_vertex, report, source=source)
    if strict and not surf.valid:
        raise surface_error(report, source)
    return surf


def read_surface(path, *, merge_tolerance: float = DEFAULT_MERGE_TOLERANCE, fill_holes: bool = False,
                 self_intersections: bool = True, strict: bool = True) -> Surface:
    """Read a surface file (OBJ, STL ascii/binary, PLY, OFF, VTK, VTU) and run surface intake.

    Quads are split into triangles along their flatter diagonal; other polygons are rejected.
    Raises :class:`SurfaceReadError` for a file that cannot be read and (with strict=True) a
    :class:`SurfaceError` subclass for a surface with defects. The file is only read.
    Options as in :func:`check_surface`.
    """
    v, f, quads = read_surface_arrays(path)
    surf = check_surface(v, f, merge_tolerance=merge_tolerance, fill_holes=fill_holes,
                         self_intersections=self_intersections, strict=strict, source=str(path))
    surf.quads_split = quads
    return surf


def read_surface_arrays(path):
    """Raw triangles of a surface file: (V #V by 3 float64, F #F by 3 int64, number of quads split).
    No cleaning or checking. Raises :class:`SurfaceReadError`."""
    path = Path(path)
    if not path.is_file():
        raise SurfaceReadError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix not in SURFACE_SUFFIXES:
        raise SurfaceReadError(f"{path}: unknown surface format {suffix!r} (expected one of "
                               f"{', '.join(SURFACE_SUFFIXES)})")
    if suffix in (".obj", ".off"):
        # Our own readers: meshio's lose OBJ numbering on UV seams and read triangle-only OFF.
        read = _core.read_obj if suffix == ".obj" else _core.read_off
        try:
            return read(str(path))
        except MeccanoError as e:
            raise SurfaceReadError(str(e)) from None
    pts, cells = read_meshio(path, SurfaceReadError, f"a {suffix[1:].upper()} surface")
    tris, quads = _triangles_of(path, pts, cells)
    f = np.vstack(tris) if tris else np.zeros((0, 3), dtype=np.int64)
    return pts, np.ascontiguousarray(f), quads


def _triangles_of(path, pts, cells):
    """Triangles of meshio cell blocks: quads split, points and wire edges ignored, anything else
    rejected. Returns (list of #T by 3 int64 arrays, number of quads)."""
    tris, quads = [], 0
    for c in cells:
        if c.type == "triangle":
            tris.append(cell_indices(path, [c], 3, SurfaceReadError))
        elif c.type == "quad":
            q = cell_indices(path, [c], 4, SurfaceReadError)
            try:
                tris.append(_core.split_quads(pts, q))
            except MeccanoError as e:
                raise SurfaceReadError(f"{path}: {e}") from None
            quads += len(q)
        elif c.type in ("vertex", "line", "line3"):
            continue  # points and wire edges carry no surface
        elif c.type.startswith("polygon"):
            data = np.asarray(c.data)
            n = data.shape[1] if data.ndim == 2 else "several"
            raise SurfaceReadError(f"{path}: {len(data)} polygons with {n} corners; only triangles and quads are "
                                   "accepted (triangulate the polygons first)")
        else:
            raise SurfaceReadError(f"{path}: contains {c.type} cells; a surface of triangles is expected "
                                   "(for a volume mesh, extract its boundary first)")
    return tris, quads


def write_surface(path, surface: Surface) -> None:
    """Write a surface (any meshio surface format, by the file ending) atomically."""
    import meshio

    mesh = meshio.Mesh(surface.vertices, [("triangle", surface.faces)])
    atomic_output(path, lambda tmp: meshio.write(tmp, mesh, file_format=_meshio_format(path)))


def _meshio_format(path) -> str:
    suffix = Path(path).suffix.lower()
    formats = {".obj": "obj", ".stl": "stl", ".ply": "ply", ".off": "off", ".vtk": "vtk", ".vtu": "vtu"}
    if suffix not in formats:
        raise MeccanoError(f"{path}: cannot write surface format {suffix!r} (use one of {', '.join(formats)})")
    return formats[suffix]


def _empty_report() -> dict:
    return {"defects": [], "genus": None}


# --- text -----------------------------------------------------------------------------------

def format_defects(report: dict, per_kind: int = 5) -> str:
    """Defects grouped by kind, the first ``per_kind`` of each spelled out. This text is the message
    of :class:`SurfaceError` and the defect section of ``meccano check``."""
    groups: dict[str, list] = {}
    for d in report["defects"]:
        groups.setdefault(d["kind"], []).append(d)
    lines = []
    for kind, ds in groups.items():
        head = f"{len(ds)} {_LABEL.get(kind, kind)}"
        if kind == "boundary_loop":
            head += f" ({report['boundary_edges']} boundary edges; fill them with --fill-holes / fill_holes=True)"
        lines.append(f"- {head}:")
        for d in ds[:per_kind]:
            lines.append(f"    {d['message']}")
        if len(ds) > per_kind:
            lines.append(f"    ... and {len(ds) - per_kind} more")
    return "\n".join(lines)


def format_report(report: dict, title: str = "") -> str:
    """A readable intake report."""
    c = report["cleaning"]
    n_def = len(report["defects"])
    verdict = (f"VALID: closed, manifold, no self-intersections, genus {report.get('genus')}" if n_def == 0
               else f"NOT VALID for the meccano method ({n_def} defect{'s' if n_def != 1 else ''})")
    lines = [f"{title}: {verdict}" if title else verdict]
    lines.append(f"  input:        {report['input_vertices']} vertices, {report['input_faces']} triangles")
    if report["vertices"] or report["faces"]:
        lines.append(f"  cleaned:      merged {c['merged_vertices']} coincident vertices (distance <= "
                     f"{c['merge_distance']:.3g}), dropped {c['unreferenced_vertices']} unreferenced vertices, "
                     f"{c['collapsed_faces']} collapsed and {c['duplicate_faces']} duplicate triangles")
        for h in report["filled_holes"]:
            lines.append(f"  filled hole:  {h['boundary_edges']} boundary edges closed with {h['new_faces']} "
                         f"triangles and {h['new_vertices']} new vertices")
        genus = report["genus"] if report["genus"] is not None else "undefined"
        loops = report["boundary_loops"]
        lines.append(f"  surface:      {report['vertices']} vertices, {report['edges']} edges, {report['faces']} "
                     f"triangles; Euler characteristic {report['euler_characteristic']}, genus {genus}")
        lines.append(f"  topology:     {report['components']} component(s), {len(loops)} boundary loop(s)"
                     + (f" of {', '.join(str(l['edges']) for l in loops)} edges" if loops else "")
                     + f", {report['non_manifold_edges']} non-manifold edges, "
                     f"{report['non_manifold_vertices']} non-manifold vertices")
        orient = "consistent" if report["orientable"] else "NOT orientable"
        lines.append(f"  orientation:  {orient}; {report['flipped_faces']} triangles flipped to face outward "
                     f"(enclosed volume {report['signed_volume']:.6g})")
        si = report["self_intersections"]
        lines.append("  self-intersections: " + ("not checked" if si is None else str(si)))
        if report["indices"] == "output":
            lines.append("  (indices below refer to the repaired surface)")
    if n_def:
        lines.append("defects:")
        lines.append(format_defects(report))
    return "\n".join(lines)
