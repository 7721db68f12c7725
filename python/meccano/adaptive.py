"""The meccano mesh that refines and coarsens in place (the paper's Section 4).

A meccano mesh is a nested Kossaczky refinement of the cube mapped onto the solid, so it can be
refined and coarsened locally, conformingly and in place, with exact transfer of per-node P1
data. :class:`AdaptiveMesh` keeps what that needs: the refinement forest, each node's position
in the solid and in the meccano, the boundary flags and the surface map Pi. One implementation,
in the Rust core (``meccano_core::mesher::adaptive_mesh``); this module checks marks and data,
keeps numpy views fresh, and saves and loads.

Example::

    import meccano, numpy as np
    m = meccano.AdaptiveMesh.box([0, 0, 0], [1, 1, 1], level=6)
    u = m.points[:, 0] ** 1                      # a P1 field
    near = np.linalg.norm(m.points[m.tets].mean(axis=1) - 0.5, axis=1) < 0.2
    u = m.refine(near * 3, u)                    # 3 bisections there: h / 2
    u = m.coarsen(np.full(len(m.tets), 3), u)    # back, where whole patches allow it
    m.save("box.vtu"); m2 = meccano.load("box.vtu")

The save format (a VTU ParaView opens, everything else in its field data) is described in
``docs/parts/adaptive-mesh.md``.
"""
from __future__ import annotations

import contextlib
import io as _stdio
import warnings
from pathlib import Path

import numpy as np

from . import _core
from ._core import UntanglingError  # an adapt the local repair could not keep valid (mesh unchanged)
from .io import MeshReadError, atomic_output

#: Version of the field-data layout written by :meth:`AdaptiveMesh.save`.
SAVE_FORMAT = 1
_PREFIX = "meccano_"


class NotAMeccanoMeshError(MeshReadError):
    """The file is a mesh, but not a saved meccano mesh: it holds no refinement forest to adapt."""


class AdaptiveMesh:
    """A conforming tetrahedral meccano mesh that refines and coarsens in place.

    Current state (numpy arrays, fresh after every refine/coarsen; treat as read-only):
    ``points`` #P by 3 physical coordinates; ``tets`` #T by 4 int64, positively oriented,
    conforming; ``boundary`` #P bool (nodes on the domain boundary); ``parametric`` #P by 3
    each node's position in the meccano (the solid's units; the box's own coordinates for a
    box); ``level`` #T bisection level of each tetrahedron's forest leaf; ``diagonal`` the
    bounding-box diagonal of the solid. ``last_report`` says what the last adapt did and how
    long each part took.

    Local repair: after an adapt, tetrahedra that are inverted or below ``repair_q1`` (default:
    the initial mesh's minimum q1; 0 for a box, which cannot degrade) are repaired by SUS on
    the nodes within ``repair_rings`` rings of them, boundary nodes sliding on the surface.
    """

    def __init__(self, core: "_core.AdaptiveMesh"):
        self._m = core
        self.last_report: dict = {}
        self._refresh()

    def _refresh(self):
        m = self._m
        self.points = m.points
        self.tets = m.tets
        self.boundary = m.boundary
        self.parametric = m.parametric
        self.level = m.level
        self.diagonal = float(m.diagonal)
        for a in (self.points, self.tets, self.boundary, self.parametric, self.level):
            a.flags.writeable = False

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def box(cls, lo, hi, level: int) -> "AdaptiveMesh":
        """The box [lo, hi] (3 floats each, lo < hi): the Kuhn mesh of the cube (6 tetrahedra)
        after ``level`` uniform bisections (3 per halving of h), mapped affinely. No surface
        map is needed: the boundary is planar."""
        lo = _triple(lo, "lo")
        hi = _triple(hi, "hi")
        if isinstance(level, bool) or not isinstance(level, (int, np.integer)) or level < 0:
            raise _core.MeccanoError(f"level must be a non-negative integer, got {level!r}")
        return cls(_core.AdaptiveMesh.unit_box(lo, hi, int(level)))

    # -- sizes and extras -----------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return len(self.points)

    @property
    def n_tets(self) -> int:
        return len(self.tets)

    @property
    def unit(self) -> np.ndarray:
        """#P by 3 positions in the unit cube (the meccano's own frame)."""
        return self._m.unit

    @property
    def leaf_of_tet(self) -> np.ndarray:
        """#T forest leaf id of each tetrahedron (several share a leaf in the chord layer)."""
        return self._m.leaf_of_tet

    @property
    def node_keys(self) -> np.ndarray:
        """#P by 4 what each node is: (0, forest node) / (1, chord ends) / (2, face corners)."""
        return self._m.node_keys

    @property
    def has_surface(self) -> bool:
        return bool(self._m.has_surface)

    def surface(self):
        """(V, F) of the surface Pi maps onto (the input surface, some edges split), or None."""
        return self._m.surface()

    @property
    def repair_q1(self) -> float:
        return float(self._m.repair_q1)

    @repair_q1.setter
    def repair_q1(self, q: float) -> None:
        self._m.repair_q1 = float(q)

    @property
    def repair_rings(self) -> int:
        return int(self._m.repair_rings)

    @repair_rings.setter
    def repair_rings(self, r: int) -> None:
        if int(r) < 0:
            raise _core.MeccanoError(f"repair_rings must be >= 0, got {r}")
        self._m.repair_rings = int(r)

    @property
    def smooth_old_rings(self) -> int:
        """Rings of old nodes around a refinement's new nodes that its smoothing moves too (default
        1; 0: the new nodes alone). Their moves are undone by the coarsening that follows; no move
        pushes an element of a star at or above ``repair_q1`` below it, or makes a star already
        below it worse than its worst element."""
        return int(self._m.smooth_old_rings)

    @smooth_old_rings.setter
    def smooth_old_rings(self, r: int) -> None:
        if int(r) < 0:
            raise _core.MeccanoError(f"smooth_old_rings must be >= 0, got {r}")
        self._m.smooth_old_rings = int(r)

    def generations_below(self, leaves) -> np.ndarray:
        """#T: for each tetrahedron, the generations between its forest leaf and its nearest
        ancestor among ``leaves`` (e.g. an earlier ``leaf_of_tet``), 0 if none. Passed to
        :meth:`coarsen` these take the mesh back to that earlier mesh where patches allow::

            before = m.leaf_of_tet.copy(); u = m.refine(marks, u)
            u = m.coarsen(m.generations_below(before), u)   # the mesh and u as before
        """
        return self._m.generations_below(np.ascontiguousarray(np.asarray(leaves, dtype=np.int64).ravel()))

    # -- adaptation -----------------------------------------------------------------------
    def _marks(self, marks, what: str) -> np.ndarray:
        a = np.asarray(marks)
        if a.shape != (self.n_tets,):
            raise _core.MeccanoError(
                f"{what} marks must have one entry per tetrahedron ({self.n_tets}), got shape {a.shape}")
        if a.dtype == bool:
            return a.astype(np.int64)
        if not np.issubdtype(a.dtype, np.integer):
            if not np.issubdtype(a.dtype, np.floating) or not np.all(np.isfinite(a)) or np.any(a != np.round(a)):
                raise _core.MeccanoError(f"{what} marks must be integers or booleans, got {a.dtype}")
        a = a.astype(np.int64)
        if a.size and a.min() < 0:
            t = int(np.argmin(a))
            raise _core.MeccanoError(f"{what} marks must be >= 0: marks[{t}] = {a[t]}")
        return np.ascontiguousarray(a)

    def _data(self, data):
        if data is None:
            return None, None
        d = np.asarray(data, dtype=np.float64)
        if d.ndim not in (1, 2) or d.shape[0] != self.n_nodes or (d.ndim == 2 and d.shape[1] == 0):
            raise _core.MeccanoError(
                f"data must have one row per node ({self.n_nodes}), shape ({self.n_nodes},) or ({self.n_nodes}, k), got {d.shape}")
        return np.ascontiguousarray(d.reshape(self.n_nodes, -1)), d.ndim

    def refine(self, marks, data=None):
        """marks: #T int >= 0 (or bool): bisections wanted for each current tetrahedron
        (1 = bisect once; 3 = h / 2); conformity may bisect more. The tetrahedra of one forest
        leaf (the chord layer splits some leaves) share its largest mark.
        data: None, or #P or #P by k float64 per-node values (P1 fields) on the current nodes.
        Returns the data on the new nodes (same trailing shape), or None: kept nodes keep their
        values bit for bit, a new node gets the mean of its edge's ends (chord-layer nodes: the
        P1 value at their place in their leaf). New boundary nodes lie on the input surface
        (Pi at the meccano midpoint)."""
        return self._adapt(marks, data, "refinement", self._m.refine)

    def coarsen(self, marks, data=None):
        """marks: #T int >= 0 (or bool): generations each current tetrahedron may be coarsened
        by (a permission: a pair of siblings merges only when the whole patch around their
        refinement edge allows it; a leaf's tetrahedra share its smallest mark). Returns the
        data restricted to the remaining nodes (their values unchanged), or None. Coarsening
        with the marks that undo a refinement gives back the mesh and the data bit for bit."""
        return self._adapt(marks, data, "coarsening", self._m.coarsen)

    def _adapt(self, marks, data, what, op):
        m = self._marks(marks, what)
        d, ndim = self._data(data)
        out, report = op(m, d)
        self.last_report = report
        self._refresh()
        if out is None:
            return None
        return out[:, 0].copy() if ndim == 1 else out

    # -- files ----------------------------------------------------------------------------
    def save(self, path) -> None:
        """Write a VTU that ParaView opens (point data ``boundary``, ``parametric``; cell data
        ``level``, ``q1``) and, in its field data, what :func:`load` needs: the forest's storage
        arrays, the node positions, the surface map Pi as data. Written atomically."""
        import meshio

        from .quality import tet_quality

        path = Path(path)
        if path.suffix.lower() != ".vtu":
            raise _core.MeccanoError(f"{path}: an adaptable mesh is saved as .vtu (its field data holds the forest)")
        q, _ = tet_quality(self.points, self.tets)
        fields = {_PREFIX + "format": np.array([SAVE_FORMAT], dtype=np.int64)}
        for k, v in self._m.saved().items():
            a = np.atleast_1d(np.asarray(v))
            if a.dtype != np.uint8 and a.dtype.kind in "iu":
                a = a.astype(np.int64)
            fields[_PREFIX + k] = np.ascontiguousarray(a.ravel())
        mesh = meshio.Mesh(
            np.asarray(self.points),
            [("tetra", np.asarray(self.tets))],
            point_data={"boundary": self.boundary.astype(np.uint8), "parametric": np.asarray(self.parametric)},
            cell_data={"level": [np.asarray(self.level)], "q1": [q[:, 0]]},
        )

        def write(tmp):
            meshio.write(tmp, mesh, file_format="vtu")  # zlib-compressed binary, UInt32 headers
            _insert_field_data(tmp, fields)

        atomic_output(path, write)

    def __repr__(self) -> str:
        kind = "surface" if self.has_surface else "box"
        return f"AdaptiveMesh({kind}: {self.n_nodes} nodes, {self.n_tets} tetrahedra, levels {self.level.min()}..{self.level.max()})"


_VTK_TYPES = {np.dtype(np.float64): "Float64", np.dtype(np.int64): "Int64", np.dtype(np.uint8): "UInt8"}


def _vtk_binary(a: np.ndarray) -> str:
    """One array as VTK inline binary, zlib-compressed in one block with a UInt32 header (the
    layout meshio writes and reads, and ParaView reads)."""
    import base64
    import zlib

    raw = np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
    packed = zlib.compress(raw)
    header = np.array([1, len(raw), len(raw), len(packed)], dtype="<u4").tobytes()
    return base64.b64encode(header).decode() + base64.b64encode(packed).decode()


def _insert_field_data(path, fields: dict) -> None:
    """meshio's VTU writer drops field data: add a FieldData block to the grid it wrote."""
    parts = ["<FieldData>"]
    for name, a in fields.items():
        a = np.asarray(a)
        a = a.astype(np.int64) if a.dtype.kind in "iub" and a.dtype != np.uint8 else a
        vtk = _VTK_TYPES[a.dtype]
        if a.size == 0:
            parts.append(f'<DataArray type="{vtk}" Name="{name}" NumberOfTuples="0" format="ascii"></DataArray>')
        else:
            parts.append(f'<DataArray type="{vtk}" Name="{name}" NumberOfTuples="{a.size}" format="binary">{_vtk_binary(a)}</DataArray>')
    parts.append("</FieldData>")
    text = Path(path).read_text()
    tag = "<UnstructuredGrid>"
    i = text.index(tag) + len(tag)
    Path(path).write_text(text[:i] + "\n" + "\n".join(parts) + text[i:])


def _triple(x, name):
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise _core.MeccanoError(f"{name} must be 3 finite numbers, got {x!r}")
    return [float(c) for c in a]


_INT_FIELDS = {"forest_node_edge", "forest_verts", "forest_neigh", "forest_parent", "forest_child", "map_f", "keys",
               "born"}


def load(path) -> AdaptiveMesh:
    """Read a mesh written by :meth:`AdaptiveMesh.save` (or ``meccano mesh --out x.vtu``'s
    adaptable output) back, so that it refines and coarsens exactly as the original would.

    Raises :class:`meccano.io.MeshReadError` if the file cannot be read as a VTU, and
    :class:`NotAMeccanoMeshError` if it is a mesh without a meccano forest."""
    import meshio

    path = Path(path)
    if not path.is_file():
        raise MeshReadError(f"{path}: no such file")
    try:
        with contextlib.redirect_stdout(_stdio.StringIO()), contextlib.redirect_stderr(_stdio.StringIO()), \
                warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = meshio.read(path, file_format="vtu") if path.suffix.lower() == ".vtu" else meshio.read(path)
    except (Exception, SystemExit) as e:
        raise MeshReadError(f"{path}: cannot read as a VTU mesh ({type(e).__name__}: {e})") from None
    fd = m.field_data or {}
    if _PREFIX + "format" not in fd:
        raise NotAMeccanoMeshError(
            f"{path}: not a meccano mesh: it holds no refinement forest to adapt (no '{_PREFIX}format' field data). "
            "Get one with meccano.mesh(...) (its .adaptive) or meccano.AdaptiveMesh.box(...), then .save(path).")
    version = int(np.asarray(fd[_PREFIX + "format"]).ravel()[0])
    if version != SAVE_FORMAT:
        raise NotAMeccanoMeshError(f"{path}: meccano mesh format {version}, this meccano reads format {SAVE_FORMAT}")
    d = {}
    for k, v in fd.items():
        if not k.startswith(_PREFIX) or k == _PREFIX + "format":
            continue
        name = k[len(_PREFIX):]
        a = np.asarray(v).ravel()
        if name in _INT_FIELDS:
            if a.size and (a.min() < 0 or a.max() > 0xFFFFFFFF):
                raise NotAMeccanoMeshError(f"{path}: field {k} has values outside the 32-bit id range")
            a = a.astype(np.uint32)
        if a.dtype.kind in "iu":
            a = [int(x) for x in a] if a.size != 1 or name in _INT_FIELDS else int(a[0])
        elif a.dtype.kind == "f":
            a = [float(x) for x in a] if a.size != 1 or name.startswith(("forest_", "map_v", "map_uvw", "points", "unit", "parametric")) else float(a[0])
        d[name] = a
    # Scalars the core expects as one number, lists it expects as lists.
    for name in ("map_origin", "box_lo", "box_hi"):
        if name in d and not isinstance(d[name], list):
            d[name] = [d[name]]
    for name in ("forest_node_alive", "forest_info", "forest_level", "map_label", "forest_parent", "forest_child", "born"):
        if name in d and not isinstance(d[name], list):
            d[name] = [d[name]]
    try:
        core = _core.AdaptiveMesh.from_saved(d)
    except _core.MeccanoError as e:
        raise NotAMeccanoMeshError(f"{path}: damaged meccano mesh: {e}") from None
    out = AdaptiveMesh(core)
    if len(out.points) != len(m.points) or not np.array_equal(out.points, np.asarray(m.points, dtype=np.float64)):
        raise NotAMeccanoMeshError(f"{path}: damaged meccano mesh: its points are not those its forest data gives")
    return out
