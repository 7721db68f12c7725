"""Python API of the Kossaczky bisection engine (meccano.bisection)."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meccano import MeccanoError, tet_quality
from meccano.bisection import Polycube, RefinementForest

TORUS = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0], [2, 2, 0], [1, 2, 0], [0, 2, 0], [0, 1, 0]]


def signed_volumes(mesh):
    p = mesh.points[mesh.tets]
    return np.einsum("ij,ij->i", p[:, 1] - p[:, 0], np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0])) / 6


def assert_conforming(forest, n_cubes):
    mesh = forest.leaf_mesh()
    assert mesh.tets.shape == (forest.n_leaves, 4)
    _, inverted = tet_quality(mesh.points, mesh.tets)
    assert not inverted.any()
    assert signed_volumes(mesh).sum() == pytest.approx(n_cubes, abs=1e-12)
    faces = np.sort(mesh.tets[:, [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]]].reshape(-1, 3), axis=1)
    _, counts = np.unique(faces, axis=0, return_counts=True)
    assert counts.max() <= 2
    bf = forest.boundary_faces()
    assert (counts == 1).sum() == len(bf.faces)
    return mesh


def test_one_cube_is_six_kuhn_tetrahedra():
    f = Polycube([[0, 0, 0]])
    mesh = assert_conforming(f, 1)
    assert len(mesh.tets) == 6 and len(mesh.points) == 8
    assert (mesh.parent == -1).all() and (mesh.level == 0).all()
    assert len(f.leaves_with_all_vertices_on_boundary()) == 6
    new = f.refine(f.leaves_with_all_vertices_on_boundary())
    assert len(new) == 12 and len(f.leaves_with_all_vertices_on_boundary()) == 0
    f.coarsen(new)
    f.refine(times=3)
    mesh = assert_conforming(f, 1)
    assert len(mesh.tets) == 48 and (mesh.level == 3).all()
    assert set(np.unique(mesh.points)) == {0.0, 0.5, 1.0}


def test_local_refinement_mask_and_coarsening_round_trip():
    f = Polycube(TORUS)
    f.node_data = np.c_[f.points @ [1.0, -2.0, 0.5], f.points[:, 2]]
    before = f.leaf_mesh()
    original = set(before.leaf_ids.tolist())
    centroids = before.points[before.tets].mean(axis=1)
    new = f.refine(mask=centroids[:, 0] < 0.6, times=4)
    assert len(new) > 0 and f.n_leaves > len(before.tets)
    mesh = assert_conforming(f, len(TORUS))
    data = f.node_data
    np.testing.assert_array_equal(data[:, 0], mesh.points @ [1.0, -2.0, 0.5])
    leaf = int(new[0])
    assert f.ancestors(leaf)[-1] in original or len(f.ancestors(leaf)) > 0
    for _ in range(100):
        extra = np.setdiff1d(f.leaves(), list(original))
        if len(extra) == 0:
            break
        assert f.coarsen(extra)["removed_leaves"] > 0
    after = f.leaf_mesh()
    for a, b in zip(after.__dict__.values(), before.__dict__.values()):
        np.testing.assert_array_equal(a, b)


def test_boundary_faces_carry_cube_faces():
    f = Polycube(TORUS)
    f.refine(f.leaves()[:10], times=5)
    mesh = f.leaf_mesh()
    bf = f.boundary_faces()
    p = mesh.points[bf.faces]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    axis, upper = bf.cube_face // 2, bf.cube_face % 2
    along = normal[np.arange(len(normal)), axis]
    assert ((along > 0) == (upper == 1)).all()
    assert np.abs(along).sum() / 2 == pytest.approx(32.0)
    assert (bf.cube == bf.macro_element // 6).all()
    assert np.isin(bf.leaf, mesh.leaf_ids).all()


def test_macro_mesh_round_trip_and_errors():
    cubes = [[i, j, k] for i in range(2) for j in range(2) for k in range(2)]
    pc = Polycube(cubes)
    m = pc.leaf_mesh()
    # ALBERTA order of the macro elements, recovered from the forest.
    tets = np.array([pc.element(e)[0] for e in range(pc.n_macro_elements)])
    f = RefinementForest.from_macro(m.points, tets)
    assert f.n_leaves == 48
    with pytest.raises(MeccanoError, match="not compatible"):
        RefinementForest.from_macro(m.points, tets, np.ones(48, dtype=int))
    with pytest.raises(MeccanoError, match="refers to vertex"):
        RefinementForest.from_macro(m.points, tets + 100)
    with pytest.raises(MeccanoError, match="repeats cube"):
        Polycube([[0, 0, 0], [0, 0, 0]])
    with pytest.raises(MeccanoError, match="not face-connected"):
        Polycube([[0, 0, 0], [3, 0, 0]])
    with pytest.raises(MeccanoError, match="has type -1"):
        RefinementForest.from_macro(m.points, tets, -np.ones(48, dtype=int))
    with pytest.raises(MeccanoError, match="outside"):
        Polycube([[0, 0, 0], [2**40, 0, 0]])
    with pytest.raises(MeccanoError, match="not a leaf"):
        pc.refine([10**6])
    with pytest.raises(MeccanoError, match="mask"):
        pc.refine(mask=np.ones(3, dtype=bool))


@settings(max_examples=15, deadline=None)
@given(st.lists(st.tuples(st.booleans(), st.integers(0, 10**6), st.integers(1, 3)), min_size=1, max_size=8))
def test_random_adaptation_stays_conforming(ops):
    f = Polycube(TORUS)
    for refine, pick, k in ops:
        leaves = f.leaves()
        if refine and f.n_leaves < 5000:
            f.refine(leaves[pick % len(leaves)::max(1, len(leaves) // 7)], times=k)
        else:
            f.coarsen(leaves[pick % 3::k], levels=k)
        assert_conforming(f, len(TORUS))
