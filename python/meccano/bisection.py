"""Kossaczky bisection: a persistent refinement forest on a polycube (or a checked macro mesh).

The forest keeps every element ever created; leaves form a conforming tetrahedral mesh whose
nodes carry exact parametric (meccano) coordinates. Refinement bisects marked leaves and
whatever the conforming closure needs; coarsening merges sibling pairs whose whole patch is
marked. One implementation, in the Rust core (``meccano._core.BisectionForest``).

Element ids are forest ids: stable while the element exists, the ``leaf_ids`` of
:meth:`RefinementForest.leaf_mesh` rows. Node rows follow increasing forest node id.

Example::

    from meccano.bisection import Polycube
    forest = Polycube([[0, 0, 0]])            # one cube, 6 Kuhn tetrahedra
    forest.refine(times=3)                     # all leaves, h/2
    mesh = forest.leaf_mesh()
    near = mesh.points[mesh.tets].mean(axis=1)[:, 0] < 0.25
    new = forest.refine(mask=near)             # local refinement; ids of the new leaves
    forest.coarsen(new)                        # back one level where whole patches agree
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _core

CUBE_FACE_NAMES = ("-x", "+x", "-y", "+y", "-z", "+z")


@dataclass(frozen=True)
class LeafMesh:
    """The leaf mesh: ``points`` #P by 3 (parametric coordinates, exact dyadic), ``tets`` #T by 4
    (positively oriented), ``leaf_ids`` #T forest element ids, ``parent`` #T forest ids (-1 for
    macro elements), ``level`` #T bisections from the macro element, ``node_ids`` #P forest
    node ids."""

    points: np.ndarray
    tets: np.ndarray
    leaf_ids: np.ndarray
    parent: np.ndarray
    level: np.ndarray
    node_ids: np.ndarray


@dataclass(frozen=True)
class BoundaryFaces:
    """Faces of the leaf mesh on the domain boundary: ``faces`` #B by 3 outward oriented (into
    ``LeafMesh.points``), ``leaf`` #B owning leaf id, ``local_face`` #B (face opposite that
    vertex of the leaf's ``tets`` row), ``macro_element`` #B, and for polycubes ``cube`` #B
    (index into the cube list) and ``cube_face`` #B (0:-x 1:+x 2:-y 3:+y 4:-z 5:+z; -1 otherwise)."""

    faces: np.ndarray
    leaf: np.ndarray
    local_face: np.ndarray
    macro_element: np.ndarray
    cube: np.ndarray
    cube_face: np.ndarray


class RefinementForest:
    """A Kossaczky refinement forest. Build with :meth:`from_macro` or :class:`Polycube`."""

    def __init__(self, core: "_core.BisectionForest"):
        self._f = core

    @classmethod
    def from_macro(cls, points, tets, types=None, check_generations: int = 6) -> "RefinementForest":
        """Forest on a user macro mesh.

        points: #P by 3 float; tets: #T by 4 int in ALBERTA order (refinement edge = first two
        vertices); types: #T in {0, 1, 2} (default all 0). The mesh must be conforming and
        manifold and its labelling compatible over ``check_generations`` uniform bisections,
        else :class:`meccano.MeccanoError` says what is wrong and where.
        """
        p = np.ascontiguousarray(points, dtype=np.float64)
        t = np.ascontiguousarray(tets, dtype=np.int64)
        ty = np.zeros(len(t), dtype=np.int64) if types is None else np.ascontiguousarray(types, dtype=np.int64)
        if ty.ndim != 1:
            raise _core.MeccanoError(f"types must be a 1-D array, got shape {ty.shape}")
        return cls(_core.BisectionForest.from_macro(p, t, ty, int(check_generations)))

    # -- sizes --------------------------------------------------------------------------
    @property
    def n_leaves(self) -> int:
        return self._f.n_leaves

    @property
    def n_nodes(self) -> int:
        return self._f.n_nodes

    @property
    def n_macro_elements(self) -> int:
        return self._f.n_macro_elements

    def memory_bytes(self) -> int:
        """Heap bytes held by the forest (all levels, nodes, neighbours)."""
        return self._f.memory_bytes()

    # -- queries ------------------------------------------------------------------------
    def leaves(self) -> np.ndarray:
        """Leaf ids, increasing (the rows of :meth:`leaf_mesh`)."""
        return self._f.leaves()

    def leaf_mesh(self) -> LeafMesh:
        return LeafMesh(*self._f.leaf_mesh())

    @property
    def points(self) -> np.ndarray:
        """#P by 3 parametric coordinates of the leaf-mesh nodes."""
        return self._f.leaf_mesh()[0]

    def boundary_faces(self) -> BoundaryFaces:
        return BoundaryFaces(*self._f.boundary_faces())

    def ancestors(self, element: int) -> np.ndarray:
        """Ancestors of a forest element, parent first, macro element last."""
        return np.asarray(self._f.ancestors(int(element)), dtype=np.int64)

    def element(self, element: int):
        """(ALBERTA-ordered vertices as forest node ids, type, level) of a forest element."""
        return self._f.element(int(element))

    def leaves_with_all_vertices_on_boundary(self) -> np.ndarray:
        """Ids of leaves whose four vertices all lie on the domain boundary."""
        mesh = self.leaf_mesh()
        on_boundary = np.zeros(len(mesh.points), dtype=bool)
        on_boundary[self.boundary_faces().faces.ravel()] = True
        return mesh.leaf_ids[on_boundary[mesh.tets].all(axis=1)]

    # -- node data ----------------------------------------------------------------------
    @property
    def node_data(self) -> np.ndarray:
        """#P by k per-node data carried along: refinement sets a new node to the mean of its
        edge's ends (exact for P1 fields), coarsening drops removed nodes' rows."""
        return self._f.node_data()

    @node_data.setter
    def node_data(self, values) -> None:
        v = np.asarray(values, dtype=np.float64)
        if v.ndim == 1:
            v = v[:, None]
        self._f.set_node_data(np.ascontiguousarray(v))

    # -- adaptation ---------------------------------------------------------------------
    def _marked(self, leaves, mask) -> np.ndarray:
        if (leaves is None) == (mask is None):
            raise _core.MeccanoError("give exactly one of leaves (ids) or mask (one bool per leaf)")
        if mask is not None:
            m = np.asarray(mask)
            if m.dtype != bool or m.shape != (self.n_leaves,):
                raise _core.MeccanoError(
                    f"mask must be a bool array with one entry per leaf ({self.n_leaves}), got {m.dtype} {m.shape}")
            return self.leaves()[m]
        ids = np.asarray(leaves)
        if ids.dtype == bool:
            raise _core.MeccanoError("boolean leaves: pass it as mask=")
        return np.ascontiguousarray(ids, dtype=np.int64).ravel()

    def refine(self, leaves=None, *, mask=None, times: int = 1) -> np.ndarray:
        """Bisect marked leaves ``times`` times, plus whatever keeps the mesh conforming.

        leaves: leaf ids; or mask: #T bool over the current leaves; neither = all leaves.
        Returns the ids of the leaves created (increasing): the place to look for what to refine
        next.
        """
        marked = self.leaves() if leaves is None and mask is None else self._marked(leaves, mask)
        return self._f.refine(marked, int(times))

    def coarsen(self, leaves=None, *, mask=None, levels: int = 1) -> dict:
        """Allow marked leaves to be coarsened by up to ``levels`` generations; a pair merges
        only when its whole coarsening patch is marked. Returns ``removed_leaves``,
        ``removed_nodes`` and ``merged_parents`` (ids of the elements that are leaves again).
        """
        return self._f.coarsen(self._marked(leaves, mask), int(levels))


class Polycube(RefinementForest):
    """Forest on a polycube: ``cubes`` #C by 3 integer minimum corners of face-connected unit
    cubes forming a manifold solid (one cube = genus 0, a ring = torus). Each cube is split into
    6 Kuhn tetrahedra (type 0, ALBERTA order) so that refinement terminates and stays conforming
    across cube faces; cube ``i`` owns macro elements ``6 i .. 6 i + 5``."""

    def __init__(self, cubes):
        c = np.ascontiguousarray(np.asarray(cubes, dtype=np.int64).reshape(-1, 3))
        super().__init__(_core.BisectionForest.from_polycube(c))
        self.cubes = c.copy()
