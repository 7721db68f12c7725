"""Reading and writing meshes (meshio underneath); outputs are written atomically."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from ._core import MeccanoError


class MeshReadError(MeccanoError):
    """A file could not be read as the mesh that was asked for."""


def atomic_output(path, write):
    """Call ``write(tmp_path)`` and move the result onto ``path`` only once it is complete,
    so a failed or interrupted write never leaves a truncated file behind."""
    path = Path(path)
    suffix = "".join(path.suffixes)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=suffix, dir=path.parent or ".")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_tet_mesh(path):
    """Read any meshio-readable tetrahedral mesh. Returns (points #P by 3, tets #T by 4)."""
    import meshio

    path = Path(path)
    if not path.is_file():
        raise MeshReadError(f"{path}: no such file")
    try:
        m = meshio.read(path)
    except Exception as e:  # meshio raises many types; the user needs the file and the reason
        raise MeshReadError(f"{path}: cannot read as a mesh ({type(e).__name__}: {e})") from None
    tets = [c.data for c in m.cells if c.type == "tetra"]
    if not tets:
        kinds = ", ".join(sorted({c.type for c in m.cells})) or "none"
        raise MeshReadError(f"{path}: no tetrahedra in this file (cell types: {kinds})")
    pts = np.asarray(m.points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise MeshReadError(f"{path}: points must be N by 3, got shape {pts.shape}")
    if pts.shape[1] == 2:
        pts = np.hstack([pts, np.zeros((len(pts), 1))])
    return pts, np.vstack(tets).astype(np.int64)


def write_tet_mesh(path, points, tets, point_data=None, cell_data=None):
    """Write a tetrahedral mesh; the format follows the file ending (.vtu, .msh, .mesh, ...)."""
    import meshio

    cd = {k: [np.asarray(v)] for k, v in (cell_data or {}).items()}
    mesh = meshio.Mesh(np.asarray(points), [("tetra", np.asarray(tets))], point_data=point_data or {}, cell_data=cd)
    kwargs = {"file_format": "gmsh22", "binary": False} if Path(path).suffix.lower() == ".msh" else {}
    atomic_output(path, lambda tmp: meshio.write(tmp, mesh, **kwargs))
