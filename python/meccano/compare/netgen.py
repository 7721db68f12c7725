"""NETGEN (PyPI ``netgen-mesher``) volume meshing of a fixed surface triangulation.

The surface goes in as NETGEN surface elements of one face descriptor (domain 1 inside, 0
outside); NETGEN keeps it and fills the inside. ``delaunay=True`` is NETGEN's default
(Delaunay fill, advancing front where it fails), ``delaunay=False`` the advancing front alone
(the paper's Table 2 "without Delaunay"). The paper ran five optimisation steps; so do we.
NETGEN lists its tetrahedra negatively oriented; the caller measures orientation and flips.
"""
from __future__ import annotations

import time

import numpy as np

DISTRIBUTION = "netgen-mesher"
MODULE = "netgen"


def mesh(vertices, faces, delaunay: bool = True, optsteps3d: int = 5):
    """Fill a closed surface with tetrahedra, keeping the surface.

    vertices: #V by 3 float; faces: #F by 3 int (closed, outward normals).
    delaunay: Delaunay fill first (NETGEN default) or advancing front only.
    optsteps3d: NETGEN volume optimisation steps.
    Returns (points #P by 3, tets #T by 4 int64 as NETGEN orients them, seconds).
    Raises RuntimeError when NETGEN gives up (it then leaves the volume empty).
    """
    from netgen.csg import Pnt
    from netgen.meshing import Element2D, FaceDescriptor, Mesh, MeshingParameters, MeshPoint

    m = Mesh(dim=3)
    ids = [m.Add(MeshPoint(Pnt(*map(float, p)))) for p in np.asarray(vertices, dtype=np.float64)]
    fd = m.Add(FaceDescriptor(surfnr=1, domin=1, domout=0, bc=1))
    for tri in np.asarray(faces):
        m.Add(Element2D(fd, [ids[int(i)] for i in tri]))
    mp = MeshingParameters(delaunay=bool(delaunay), optsteps3d=int(optsteps3d))
    t0 = time.perf_counter()
    m.GenerateVolumeMesh(mp)
    seconds = time.perf_counter() - t0
    points = np.array([p.p for p in m.Points()], dtype=np.float64).reshape(-1, 3)
    tets = np.array([[v.nr - 1 for v in el.vertices] for el in m.Elements3D()], dtype=np.int64).reshape(-1, 4)
    if len(tets) == 0:
        raise RuntimeError("NETGEN produced no tetrahedra (volume meshing failed)")
    return points, tets, seconds
