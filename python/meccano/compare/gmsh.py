"""Gmsh (PyPI ``gmsh``) volume meshing of a fixed discrete surface.

The triangulation becomes a discrete surface, classified (angle pi: one patch per connected
piece, without reparametrisation, so its mesh is kept as it is), closed by a surface loop and
filled by the chosen 3-D algorithm: 1 = Delaunay, 10 = HXT (parallel Delaunay).
"""
from __future__ import annotations

import math
import time

import numpy as np

DISTRIBUTION = "gmsh"
MODULE = "gmsh"
ALGORITHMS = {"delaunay": 1, "hxt": 10}


def mesh(vertices, faces, algorithm: str = "delaunay", threads: int = 0):
    """Fill a closed surface with tetrahedra, keeping the surface.

    vertices: #V by 3 float; faces: #F by 3 int (closed).
    algorithm: "delaunay" or "hxt".
    threads: Gmsh's General.NumThreads (0: Gmsh's default).
    Returns (points #P by 3, tets #T by 4 int64, seconds of classification and meshing).
    """
    import gmsh

    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", int(threads))
        gmsh.option.setNumber("Mesh.Algorithm3D", ALGORITHMS[algorithm])
        gmsh.model.add("surface")
        s = gmsh.model.addDiscreteEntity(2)
        gmsh.model.mesh.addNodes(2, s, np.arange(1, len(v) + 1), v.ravel())
        gmsh.model.mesh.addElementsByType(s, 2, [], (f + 1).ravel())
        t0 = time.perf_counter()
        gmsh.model.mesh.classifySurfaces(math.pi, True, False, math.pi)
        surfaces = [tag for _, tag in gmsh.model.getEntities(2)]
        loop = gmsh.model.geo.addSurfaceLoop(surfaces)
        gmsh.model.geo.addVolume([loop])
        gmsh.model.geo.synchronize()
        gmsh.model.mesh.generate(3)
        seconds = time.perf_counter() - t0
        tags, coords, _ = gmsh.model.mesh.getNodes()
        index = np.zeros(int(tags.max()) + 1, dtype=np.int64)
        index[tags.astype(np.int64)] = np.arange(len(tags))
        _, nodes = gmsh.model.mesh.getElementsByType(4)
        points = coords.reshape(-1, 3).astype(np.float64)
        tets = index[nodes.astype(np.int64)].reshape(-1, 4)
    finally:
        gmsh.finalize()
    if len(tets) == 0:
        raise RuntimeError("Gmsh produced no tetrahedra")
    return points, tets, seconds
