"""The adaptable meccano mesh: refine and coarsen in place, exact P1 transfer, save and load."""
import numpy as np
import pytest

import meccano
from meccano import AdaptiveMesh, MeccanoError, NotAMeccanoMeshError


def assert_valid_mesh(m):
    """No inverted tetrahedron (exact predicate); conforming: every face is shared by at most
    two tetrahedra and every unshared face has only boundary nodes (no hanging node)."""
    _, inverted = meccano.tet_quality(m.points, m.tets)
    assert not inverted.any(), f"{inverted.sum()} inverted"
    faces = np.sort(m.tets[:, [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]]].reshape(-1, 3), axis=1)
    uniq, counts = np.unique(faces, axis=0, return_counts=True)
    assert counts.max() <= 2
    assert m.boundary[uniq[counts == 1]].all(), "an unshared face off the boundary (hanging node)"


def linear(p):
    return 1.5 * p[:, 0] - 2.0 * p[:, 1] + 0.25 * p[:, 2] + 3.0


def ball_marks(m, centre, radius, count):
    c = m.points[m.tets].mean(axis=1)
    return np.where(np.linalg.norm(c - centre, axis=1) < radius, count, 0)


def back_to(m, level):
    """Coarsening marks that let every tetrahedron go back up to `level`, no further."""
    return np.maximum(m.level - level, 0)


def test_box_refine_then_coarsen_is_the_identity_with_bit_identical_data():
    m = AdaptiveMesh.box([-1.0, 2.0, 0.5], [0.0, 3.0, 1.5], 6)
    pts0, tets0 = m.points.copy(), m.tets.copy()
    rng = np.random.default_rng(1)
    data = rng.standard_normal((m.n_nodes, 2))
    d1 = m.refine(ball_marks(m, [-0.3, 2.4, 0.9], 0.3, 3), data)
    assert m.n_tets > len(tets0) and d1.shape == (m.n_nodes, 2)
    assert_valid_mesh(m)
    d2 = m.coarsen(back_to(m, 6), d1)
    assert np.array_equal(m.points, pts0) and np.array_equal(m.tets, tets0)
    assert np.array_equal(d2, data)  # bit for bit


def test_box_p1_field_is_interpolated_exactly_and_restricted_exactly():
    m = AdaptiveMesh.box([0.0, 0.0, 0.0], [2.0, 1.0, 0.5], 6)
    u = linear(m.points)
    for step in range(4):
        u = m.refine(ball_marks(m, [0.4 + 0.3 * step, 0.5, 0.25], 0.25, 3), u)
        assert np.abs(u - linear(m.points)).max() <= 1e-13
        kept = {tuple(p): x for p, x in zip(m.points, u)}
        u = m.coarsen(np.minimum(back_to(m, 6), 2), u)
        # Coarsening only drops rows: every remaining value is the one it had.
        assert all(kept[tuple(p)] == x for p, x in zip(m.points, u))
        assert_valid_mesh(m)
    assert m.level.max() > 6


def test_box_conforming_and_levels():
    m = AdaptiveMesh.box([0, 0, 0], [1, 1, 1], 3)
    assert m.n_tets == 6 * 8 and not m.has_surface
    m.refine(ball_marks(m, [0.1, 0.1, 0.1], 0.3, 5))
    assert_valid_mesh(m)
    # Conforming: every interior face is shared by exactly two tetrahedra.
    faces = np.sort(m.tets[:, [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]]].reshape(-1, 3), axis=1)
    _, counts = np.unique(faces, axis=0, return_counts=True)
    assert counts.max() == 2
    on_box = np.any((m.points == 0) | (m.points == 1), axis=1)
    assert np.array_equal(on_box, m.boundary)


def test_bad_marks_and_data_are_typed_errors():
    m = AdaptiveMesh.box([0, 0, 0], [1, 1, 1], 3)
    with pytest.raises(MeccanoError, match="one entry per tetrahedron"):
        m.refine(np.ones(m.n_tets - 1, dtype=int))
    with pytest.raises(MeccanoError, match=">= 0"):
        m.coarsen(-np.ones(m.n_tets, dtype=int))
    with pytest.raises(MeccanoError, match="integers or booleans"):
        m.refine(np.full(m.n_tets, 0.5))
    with pytest.raises(MeccanoError, match="one row per node"):
        m.refine(np.ones(m.n_tets, dtype=int), np.zeros(m.n_nodes + 1))
    with pytest.raises(MeccanoError, match="lo < hi"):
        AdaptiveMesh.box([0, 0, 0], [1, 0, 1], 3)
    assert m.n_tets == 48  # nothing changed


def test_save_load_round_trip_then_the_same_adapts_give_the_same_mesh(tmp_path):
    m = AdaptiveMesh.box([0, 0, 0], [1, 2, 1], 6)
    m.refine(ball_marks(m, [0.3, 0.5, 0.5], 0.3, 3))
    m.coarsen(ball_marks(m, [0.3, 0.3, 0.5], 0.2, 2))
    path = tmp_path / "box.vtu"
    m.save(path)
    m2 = meccano.load(path)
    assert np.array_equal(m2.points, m.points) and np.array_equal(m2.tets, m.tets)
    assert np.array_equal(m2.level, m.level) and np.array_equal(m2.parametric, m.parametric)
    for mesh in (m, m2):
        mesh.refine(ball_marks(mesh, [0.6, 1.2, 0.4], 0.3, 4))
        mesh.coarsen(ball_marks(mesh, [0.5, 0.9, 0.4], 0.3, 3))
    assert np.array_equal(m2.points, m.points) and np.array_equal(m2.tets, m.tets)


def test_load_of_a_foreign_vtu_says_it_is_not_a_meccano_mesh(tmp_path):
    m = AdaptiveMesh.box([0, 0, 0], [1, 1, 1], 3)
    path = tmp_path / "plain.vtu"
    meccano.io.write_tet_mesh(path, m.points, m.tets)
    with pytest.raises(NotAMeccanoMeshError, match="not a meccano mesh.*AdaptiveMesh.box|meccano.mesh"):
        meccano.load(path)
    with pytest.raises(meccano.io.MeshReadError, match="no such file"):
        meccano.load(tmp_path / "missing.vtu")
    (tmp_path / "junk.vtu").write_text("not xml")
    with pytest.raises(meccano.io.MeshReadError):
        meccano.load(tmp_path / "junk.vtu")


# ---- a real surface: the bunny ------------------------------------------------------------

DATA = __import__("pathlib").Path(__file__).resolve().parent.parent / "data" / "surfaces"


@pytest.fixture(scope="module")
def bunny():
    s = meccano.read_surface(DATA / "stanford-bunny.obj", fill_holes=True, self_intersections=False)
    res = meccano.mesh(s.vertices, s.faces)  # the default size: 20k tetrahedra
    return s, res


def surface_distance(points, v, f):
    """Distance of each point to the triangles (v, f), by closest points on every triangle near it."""
    from scipy.spatial import cKDTree

    tri = v[f]
    centre = tri.mean(axis=1)
    radius = np.linalg.norm(tri - centre[:, None, :], axis=2).max(axis=1)
    tree = cKDTree(centre)
    out = np.empty(len(points))
    for i, p in enumerate(points):
        _, near = tree.query(p, k=min(64, len(f)))
        best = np.inf
        for t in np.atleast_1d(near):
            best = min(best, _point_triangle(p, *tri[t]))
        # Any closer triangle would have its centre within best + its radius.
        far = tree.query_ball_point(p, best + radius.max())
        for t in far:
            best = min(best, _point_triangle(p, *tri[t]))
        out[i] = best
    return out


def _point_triangle(p, a, b, c):
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = ab @ ap, ac @ ap
    if d1 <= 0 and d2 <= 0:
        return np.linalg.norm(ap)
    bp = p - b
    d3, d4 = ab @ bp, ac @ bp
    if d3 >= 0 and d4 <= d3:
        return np.linalg.norm(bp)
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        return np.linalg.norm(p - (a + d1 / (d1 - d3) * ab))
    cp = p - c
    d5, d6 = ab @ cp, ac @ cp
    if d6 >= 0 and d5 <= d6:
        return np.linalg.norm(cp)
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        return np.linalg.norm(p - (a + d2 / (d2 - d6) * ac))
    va = d3 * d6 - d5 * d4
    if va <= 0 and d4 - d3 >= 0 and d5 - d6 >= 0:
        return np.linalg.norm(p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b)))
    denom = 1.0 / (va + vb + vc)
    return np.linalg.norm(p - (a + ab * vb * denom + ac * vc * denom))


def near(m, p, r):
    return np.linalg.norm(m.points[m.tets].mean(axis=1) - p, axis=1) < r


def test_mesh_returns_the_adaptable_mesh_with_the_same_arrays(bunny):
    _, res = bunny
    m = res.adaptive
    assert m.has_surface
    assert np.array_equal(m.points, res.points) and np.array_equal(m.tets, res.tets)
    assert np.array_equal(m.boundary, res.boundary) and np.array_equal(m.parametric, res.parametric)


def test_bunny_refine_then_coarsen_is_bit_identical_and_new_boundary_nodes_are_on_the_surface(bunny):
    s, res = bunny
    m = copy_of(res.adaptive)
    pts0, tets0 = m.points.copy(), m.tets.copy()
    data = np.random.default_rng(2).standard_normal((m.n_nodes, 3))
    before = m.leaf_of_tet.copy()
    old = {tuple(p) for p in pts0}
    centre = m.points[m.boundary][np.argmax(m.points[m.boundary][:, 1])]  # on the surface
    d1 = m.refine(near(m, centre, 0.08 * m.diagonal) * 3, data)
    assert_valid_mesh(m)
    new_b = np.array([tuple(p) not in old for p in m.points]) & m.boundary
    assert new_b.sum() > 20
    dist = surface_distance(m.points[new_b], s.vertices, s.faces)
    assert dist.max() <= 1e-9 * m.diagonal, dist.max() / m.diagonal
    d2 = m.coarsen(m.generations_below(before), d1)
    assert np.array_equal(m.points, pts0) and np.array_equal(m.tets, tets0)
    assert np.array_equal(d2, data)


def copy_of(m):
    import tempfile, os
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "m.vtu")
        m.save(path)
        return meccano.load(path)


def test_bunny_stays_valid_and_keeps_its_quality_under_moving_refine_coarsen_cycles(bunny):
    _, res = bunny
    m = copy_of(res.adaptive)
    q0 = meccano.tet_quality(m.points, m.tets)[0][:, 0]
    lo, hi = m.points.min(axis=0), m.points.max(axis=0)
    c = (lo + hi) / 2
    initial = m.leaf_of_tet.copy()
    worst_min, worst_mean, sizes = np.inf, np.inf, []
    for k in range(20):
        a = 2 * np.pi * k / 20
        p = c + 0.12 * m.diagonal * np.array([np.cos(a), 0.0, np.sin(a)])
        # h / 2 (3 bisections below the initial mesh) near p, the initial mesh elsewhere.
        depth = m.generations_below(initial)
        m.refine(near(m, p, 0.12 * m.diagonal) * np.maximum(3 - depth, 0))
        assert m.last_report["inverted_after"] == 0
        assert_valid_mesh(m)
        q = meccano.tet_quality(m.points, m.tets)[0][:, 0]
        worst_min, worst_mean = min(worst_min, q.min()), min(worst_mean, q.mean())
        m.coarsen(~near(m, p, 0.14 * m.diagonal) * m.generations_below(initial))
        assert m.last_report["inverted_after"] == 0
        assert_valid_mesh(m)
        q = meccano.tet_quality(m.points, m.tets)[0][:, 0]
        worst_min, worst_mean = min(worst_min, q.min()), min(worst_mean, q.mean())
        sizes.append(m.n_tets)
    print(f"initial min/mean q1 {q0.min():.3f}/{q0.mean():.3f}, over 20 cycles {worst_min:.3f}/{worst_mean:.3f}")
    # The heat problem's targets: 0.9 of the initial minimum and 0.03 of the mean (measured
    # with smooth_old_rings = 1: 0.953 of the minimum, the mean 0.017 below).
    assert worst_min >= 0.9 * q0.min()
    assert worst_mean >= q0.mean() - 0.03
    assert max(sizes) < 3 * min(sizes)  # coarsening keeps up with the moving refinement


def test_bunny_save_load_then_the_same_refine_gives_the_same_mesh(bunny, tmp_path):
    _, res = bunny
    m = copy_of(res.adaptive)
    centre = m.points.mean(axis=0)
    m.refine(near(m, centre, 0.1 * m.diagonal) * 2)
    m.save(tmp_path / "b.vtu")
    m2 = meccano.load(tmp_path / "b.vtu")
    assert np.array_equal(m2.points, m.points) and np.array_equal(m2.tets, m.tets)
    for x in (m, m2):
        x.refine(near(x, centre + 0.05 * x.diagonal, 0.06 * x.diagonal) * 3)
        x.coarsen(~near(x, centre, 0.05 * x.diagonal) * 2)
    assert np.array_equal(m2.points, m.points) and np.array_equal(m2.tets, m.tets)
    assert np.array_equal(m2.parametric, m.parametric)
