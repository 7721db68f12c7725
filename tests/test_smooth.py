"""meccano.smooth (SUS) and ``meccano smooth``: tangled meshes come out valid, valid meshes stay
valid without losing minimum quality, and the result does not depend on the thread count.

A Kuhn cube mesh mapped onto a curved surface has elements with four boundary vertices (and
elements whose three boundary vertices are not on one cube face) that no inner-node move can
repair (notes/untangling-experiments.md). The tangled test meshes split every chord edge before
mapping, which removes both kinds (checked by ``assert_solvable``), so they have a solution.
"""
from __future__ import annotations

import os
import subprocess
import sys
from itertools import permutations

import meshio
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import meccano
from meccano import MeccanoError


def kuhn_cube(n: int):
    """n^3 cubes on [-1, 1]^3, 6 Kuhn tetrahedra each, positively oriented."""
    m = n + 1
    g = np.linspace(-1.0, 1.0, m)
    z, y, x = np.meshgrid(g, g, g, indexing="ij")
    pts = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    idx = lambda i, j, k: i + m * (j + m * k)  # noqa: E731
    i, j, k = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    base = np.stack([i.ravel(), j.ravel(), k.ravel()], axis=1)
    tets = []
    for perm in permutations(range(3)):
        c = base.copy()
        cols = [idx(*c.T)]
        for axis in perm:
            c[:, axis] += 1
            cols.append(idx(*c.T))
        tets.append(np.stack(cols, axis=1))
    tets = np.vstack(tets).astype(np.int64)
    return pts, orient(pts, tets)


def signed_volume(pts, tets):
    a, b, c, d = (pts[tets[:, k]] for k in range(4))
    return np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a))


def orient(pts, tets):
    neg = signed_volume(pts, tets) < 0
    tets = tets.copy()
    tets[neg] = tets[neg][:, [0, 2, 1, 3]]
    return tets


def on_boundary(c):
    return np.any(np.isclose(np.abs(c), 1.0, atol=1e-12), axis=-1)


def share_face(c):
    """c: (#edges or #faces) by k by 3 cube points; whether each group lies on one cube face."""
    return np.any(np.all(np.isclose(c, 1.0, atol=1e-12), axis=1) | np.all(np.isclose(c, -1.0, atol=1e-12), axis=1), axis=1)


def split_chords(pts, tets):
    """Split every edge whose ends are on the cube boundary but not on one face."""
    pts = list(map(tuple, pts))
    tets = [list(t) for t in tets]
    edges = {tuple(sorted((t[a], t[b]))) for t in tets for a in range(4) for b in range(a + 1, 4)}
    arr = np.array(pts)
    chords = sorted(e for e in edges if on_boundary(arr[list(e)]).all() and not share_face(arr[list(e)][None])[0])
    for a, b in chords:
        mid = len(pts)
        pts.append(tuple((np.array(pts[a]) + np.array(pts[b])) / 2))
        extra = []
        for t in tets:
            if a in t and b in t:
                t2 = [mid if v == b else v for v in t]
                t[:] = [mid if v == a else v for v in t]
                extra.append(t2)
        tets += extra
    return np.array(pts), np.array(tets, dtype=np.int64), len(chords)


def assert_solvable(cube, tets):
    bnd = on_boundary(cube)[tets]
    assert (bnd.sum(1) < 4).all(), "an element has four boundary vertices"
    for t in tets[bnd.sum(1) == 3]:
        face = [v for v in t if on_boundary(cube[v])]
        assert share_face(cube[face][None])[0], f"element {t} has a chord face"


def tangled_ellipsoid(n, semi_axes):
    cube, tets = kuhn_cube(n)
    cube, tets, nchords = split_chords(cube, tets)
    assert nchords == 12 * (n - 1)
    assert_solvable(cube, tets)
    b = on_boundary(cube)
    pts = cube.copy()
    pts[b] = cube[b] / np.linalg.norm(cube[b] / np.asarray(semi_axes), axis=1)[:, None]
    return pts, tets


def inverted(pts, tets):
    return int(meccano.tet_quality(pts, tets)[1].sum())


def min_q1(pts, tets):
    return float(meccano.tet_quality(pts, tets)[0][:, 0].min())


def boundary_nodes(tets):
    from meccano import _core

    return np.unique(_core.tet_boundary_faces(tets))


@pytest.mark.parametrize("n,axes", [(6, (1.6, 1.0, 0.6)), (8, (2.0, 0.5, 0.5))])
def test_ellipsoid_projected_cube_is_untangled(n, axes):
    pts, tets = tangled_ellipsoid(n, axes)
    before = inverted(pts, tets)
    assert before > len(tets) // 10, "the test mesh must start badly tangled"
    p0, t0 = pts.copy(), tets.copy()
    new, log = meccano.smooth(pts, tets)
    assert inverted(new, tets) == 0, log
    assert log[0]["inverted"] == before and log[-1]["inverted"] == 0
    assert log[-1]["stop"] == "converged"
    b = boundary_nodes(tets)
    assert np.array_equal(new[b], pts[b]), "boundary nodes must not move"
    assert np.array_equal(p0, pts) and np.array_equal(t0, tets), "inputs must not be modified"


@pytest.mark.parametrize("metric,power", [("condition_number", 1.0), ("mean_ratio", 2.0)])
def test_other_objectives_untangle(metric, power):
    pts, tets = tangled_ellipsoid(5, (1.6, 1.0, 0.6))
    new, log = meccano.smooth(pts, tets, metric=metric, power=power)
    assert inverted(new, tets) == 0, log


def test_random_large_perturbation_is_untangled():
    pts, tets = kuhn_cube(7)
    rng = np.random.default_rng(11)
    inner = ~on_boundary(pts)
    pts[inner] += rng.uniform(-0.9, 0.9, (inner.sum(), 3)) * (2.0 / 7)
    assert inverted(pts, tets) > len(tets) // 8
    new, log = meccano.smooth(pts, tets)
    assert inverted(new, tets) == 0, log
    assert log[-1]["mean_q1"] > 0.6


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), amplitude=st.floats(0.05, 0.3), n=st.integers(3, 5))
def test_smoothing_keeps_valid_mesh_valid_and_min_quality(seed, amplitude, n):
    pts, tets = kuhn_cube(n)
    inner = ~on_boundary(pts)
    pts[inner] += np.random.default_rng(seed).uniform(-amplitude, amplitude, (inner.sum(), 3)) * (2.0 / n)
    if inverted(pts, tets):
        return
    q0 = min_q1(pts, tets)
    new, log = meccano.smooth(pts, tets, sweeps=4, tolerance=0.0)
    assert inverted(new, tets) == 0
    assert min_q1(new, tets) >= q0
    mins = [r["min_q1"] for r in log]
    assert all(b >= a for a, b in zip(mins, mins[1:])), mins
    assert all(r["inverted"] == 0 and r["delta"] == 0.0 for r in log)
    assert log[-1]["mean_q1"] > log[0]["mean_q1"]


def test_same_result_with_one_and_two_threads(tmp_path):
    pts, tets = tangled_ellipsoid(6, (1.6, 1.0, 0.6))
    np.savez(tmp_path / "mesh.npz", p=pts, t=tets)
    code = (
        "import numpy as np, meccano, sys; d = np.load(sys.argv[1]); "
        "new, log = meccano.smooth(d['p'], d['t']); np.save(sys.argv[2], new)"
    )
    for threads in (1, 2):
        env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
        subprocess.run([sys.executable, "-c", code, str(tmp_path / "mesh.npz"), str(tmp_path / f"out{threads}.npy")],
                       check=True, env=env)
    a, b = np.load(tmp_path / "out1.npy"), np.load(tmp_path / "out2.npy")
    assert a.tobytes() == b.tobytes()
    assert inverted(a, tets) == 0


def test_fixed_nodes_stay_put():
    pts, tets = kuhn_cube(4)
    rng = np.random.default_rng(3)
    inner = np.flatnonzero(~on_boundary(pts))
    pts[inner] += rng.uniform(-0.1, 0.1, (len(inner), 3))
    keep = inner[::3]
    new, _ = meccano.smooth(pts, tets, fixed=keep, sweeps=3)
    assert np.array_equal(new[keep], pts[keep])
    moved = np.setdiff1d(inner, keep)
    assert np.any(new[moved] != pts[moved])
    mask = np.zeros(len(pts), bool)
    mask[keep] = True
    new2, _ = meccano.smooth(pts, tets, fixed=mask, sweeps=3)
    assert np.array_equal(new, new2)


def test_bad_input_gives_typed_errors():
    pts, tets = kuhn_cube(2)
    with pytest.raises(MeccanoError, match="fixed"):
        meccano.smooth(pts, tets, fixed=np.zeros(3, bool))
    with pytest.raises(MeccanoError, match="out of range"):
        meccano.smooth(pts, tets, fixed=[len(pts)])
    with pytest.raises(MeccanoError, match="negatively oriented"):
        meccano.smooth(pts, tets[:, [0, 2, 1, 3]])
    with pytest.raises(MeccanoError, match="vertex 99"):
        meccano.smooth(pts, np.array([[0, 1, 2, 99]]))
    with pytest.raises(MeccanoError, match="twice"):
        meccano.smooth(pts, np.array([[0, 1, 1, 2]]))
    bad = pts.copy()
    bad[4, 0] = np.inf
    with pytest.raises(MeccanoError, match="non-finite"):
        meccano.smooth(bad, tets)
    with pytest.raises(MeccanoError, match="metric"):
        meccano.smooth(pts, tets, metric="volume")
    with pytest.raises(MeccanoError, match="power"):
        meccano.smooth(pts, tets, power=0.5)


def test_cli_smooth_roundtrip(tmp_path):
    pts, tets = tangled_ellipsoid(5, (1.6, 1.0, 0.6))
    src, out = tmp_path / "tangled.vtu", tmp_path / "smooth.vtu"
    meshio.write(src, meshio.Mesh(pts, [("tetra", tets)]))
    before = src.read_bytes()
    r = subprocess.run([sys.executable, "-m", "meccano", "smooth", str(src), "-o", str(out), "--sweeps", "40"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "(before)" in r.stdout and "(after)" in r.stdout and "Inverted" in r.stdout
    assert src.read_bytes() == before
    m = meshio.read(out)
    t = m.cells_dict["tetra"]
    assert inverted(m.points, t) == 0
    assert np.array_equal(t, tets)
    # A missing input: a clear error, exit code 2, no output written.
    r = subprocess.run([sys.executable, "-m", "meccano", "smooth", str(tmp_path / "missing.vtu"), "-o",
                        str(tmp_path / "x.vtu")], capture_output=True, text=True)
    assert r.returncode == 2 and "no such file" in r.stderr
    assert not (tmp_path / "x.vtu").exists()


def test_cli_flips_negatively_oriented_mesh(tmp_path):
    pts, tets = kuhn_cube(3)
    src, out = tmp_path / "neg.vtu", tmp_path / "pos.vtu"
    meshio.write(src, meshio.Mesh(pts, [("tetra", tets[:, [0, 2, 1, 3]])]))
    r = subprocess.run([sys.executable, "-m", "meccano", "smooth", str(src), "-o", str(out), "--sweeps", "2"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    m = meshio.read(out)
    assert (signed_volume(m.points, m.cells_dict["tetra"]) > 0).all()
