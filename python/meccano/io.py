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


def read_meshio(path):
    """meshio.read with every failure turned into a MeshReadError naming the file.

    meshio raises many exception types on malformed files, prints to stdout and, when no reader
    accepts a file, calls sys.exit; none of that may reach a user of meccano."""
    import contextlib
    import io as _io

    import meshio

    path = Path(path)
    if not path.is_file():
        raise MeshReadError(f"{path}: no such file")
    chatter = _io.StringIO()
    try:
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            return meshio.read(path)
    except (Exception, SystemExit) as e:
        why = str(e) if not isinstance(e, SystemExit) else chatter.getvalue().strip().replace("\n", " ")
        raise MeshReadError(f"{path}: cannot read as a mesh ({why or type(e).__name__})") from None


def read_tet_mesh(path):
    """Read any meshio-readable tetrahedral mesh. Returns (points #P by 3, tets #T by 4)."""
    path = Path(path)
    m = read_meshio(path)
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
    if kwargs and (point_data or cell_data):
        # meshio's ASCII gmsh22 writer prints data values as numpy reprs under numpy 2.
        kwargs["binary"] = True
    atomic_output(path, lambda tmp: meshio.write(tmp, mesh, **kwargs))
