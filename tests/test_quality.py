"""Quality metrics: reference values, invariances, inverted elements, the CLI report."""
import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import meccano
from meccano.testing import kuhn_grid

REGULAR = np.array([[0, 0, 0], [1, 0, 0], [0.5, np.sqrt(3) / 2, 0], [0.5, np.sqrt(3) / 6, np.sqrt(2 / 3)]])


def reference_quality(p):
    """Independent formulation: S from a numerically inverted W, q3 from the dihedral-angle formula
    via the faces' normals computed by numpy."""
    W = (REGULAR[1:] - REGULAR[0]).T
    A = (p[1:] - p[0]).T
    S = A @ np.linalg.inv(W)
    sig = np.linalg.det(S)
    q1 = 3 * np.cbrt(sig) ** 2 / np.sum(S * S)
    q2 = 3 / (np.linalg.norm(S) * np.linalg.norm(np.linalg.inv(S)))
    angles = []
    for a, b in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]:
        c, d = [k for k in range(4) if k not in (a, b)]
        e = p[b] - p[a]
        u = p[c] - p[a] - np.dot(p[c] - p[a], e) / np.dot(e, e) * e
        v = p[d] - p[a] - np.dot(p[d] - p[a], e) / np.dot(e, e) * e
        angles.append(np.degrees(np.arccos(np.dot(u, v) / np.linalg.norm(u) / np.linalg.norm(v))))
    return q1, q2, min(angles)


def test_regular_tetrahedron():
    q, inv = meccano.tet_quality(REGULAR, [[0, 1, 2, 3]])
    assert not inv[0]
    assert q[0] == pytest.approx([1.0, 1.0, 70.528779], abs=1e-6)


def test_kuhn_tetrahedron():
    pts, tets = kuhn_grid(1)
    q, inv = meccano.tet_quality(pts, tets)
    assert not inv.any()
    assert q == pytest.approx(np.tile([0.755953, 0.774597, 45.0], (6, 1)), abs=1e-6)


coords = st.floats(-10, 10, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(coords, min_size=3, max_size=3), min_size=4, max_size=4),
       st.floats(1e-3, 1e3), st.lists(coords, min_size=3, max_size=3), st.integers(0, 2**32 - 1))
def test_matches_independent_formula_and_similarity_invariant(p, scale, shift, seed):
    p = np.array(p)
    vol = np.linalg.det((p[1:] - p[0]).T)
    if vol <= 1e-3 * max(1e-12, np.abs(p[1:] - p[0]).max()) ** 3:
        return  # flat or negative: covered by the inverted tests
    q, inv = meccano.tet_quality(p, [[0, 1, 2, 3]])
    assert not inv[0]
    ref = reference_quality(p)
    assert q[0] == pytest.approx(ref, rel=1e-6, abs=1e-6)
    R, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    if np.linalg.det(R) < 0:
        R[:, 0] *= -1
    moved = scale * p @ R.T + np.array(shift)
    q2, inv2 = meccano.tet_quality(moved, [[0, 1, 2, 3]])
    assert not inv2[0]
    assert q2[0] == pytest.approx(q[0], rel=1e-6, abs=1e-6)


def test_inverted_and_flat_elements_are_counted_with_zero_quality():
    flat = np.vstack([REGULAR, [[0.3, 0.3, 0.0]]])
    q, inv = meccano.tet_quality(flat, [[0, 2, 1, 3], [0, 1, 2, 4]])
    assert inv.tolist() == [True, True]
    assert (q == 0).all()
    rep = meccano.quality_report(flat, [[0, 1, 2, 3], [0, 2, 1, 3], [1, 0, 3, 2]], auto_orient=False)
    assert rep["inverted"] == 1
    assert rep["q1"]["below"]["0.1"] == 1


def test_report_of_structured_grid():
    n = 4
    pts, tets = kuhn_grid(n)
    rep = meccano.quality_report(pts, tets)
    assert rep["nodes"] == (n + 1) ** 3 and rep["tets"] == 6 * n**3
    assert rep["boundary_faces"] == 12 * n * n
    assert rep["boundary_nodes"] == (n + 1) ** 3 - (n - 1) ** 3
    assert rep["inverted"] == 0 and not rep["orientation_flipped"]
    assert rep["q1"]["min"] == pytest.approx(0.755953, abs=1e-6)
    assert rep["q3"]["mean"] == pytest.approx(45.0)
    # Mostly negative (NETGEN's convention) is measured flipped, or counted inverted on request.
    neg = tets[:, [0, 2, 1, 3]]
    assert meccano.quality_report(pts, neg)["orientation_flipped"]
    assert meccano.quality_report(pts, neg, auto_orient=False)["inverted"] == len(tets)


def test_bad_arrays_are_typed_errors():
    with pytest.raises(meccano.MeccanoError, match="refers to vertex 9"):
        meccano.tet_quality(REGULAR, [[0, 1, 2, 9]])
    with pytest.raises(meccano.MeccanoError, match="N by 4"):
        meccano.tet_quality(REGULAR, [[0, 1, 2]])
    with pytest.raises(meccano.MeccanoError, match="non-finite"):
        meccano.quality_report(np.vstack([REGULAR[:3], [[np.nan, 0, 0]]]), [[0, 1, 2, 3]])


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "meccano", *args], capture_output=True, text=True)


@pytest.mark.parametrize("ext", [".vtu", ".msh", ".mesh"])
def test_cli_quality_json_round_trips_formats(tmp_path, ext):
    pts, tets = kuhn_grid(3)
    path = tmp_path / f"grid{ext}"
    meccano.io.write_tet_mesh(path, pts, tets)
    r = run_cli("quality", str(path), "--json")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    assert set(rep) >= {"nodes", "tets", "boundary_nodes", "boundary_faces", "inverted", "q1", "q2", "q3"}
    assert rep["tets"] == 162 and rep["nodes"] == 64 and rep["inverted"] == 0
    for m in ("q1", "q2", "q3"):
        assert set(rep[m]) == {"min", "mean", "below"}
    table = run_cli("quality", str(path))
    assert table.returncode == 0 and "q1" in table.stdout and "162" in table.stdout


def test_cli_errors_are_clear(tmp_path):
    r = run_cli("quality", str(tmp_path / "missing.vtu"))
    assert r.returncode == 2 and "no such file" in r.stderr
    surf = tmp_path / "tri.obj"
    surf.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    r = run_cli("quality", str(surf))
    assert r.returncode == 2 and "no tetrahedra" in r.stderr
    garbage = tmp_path / "junk.vtu"
    garbage.write_bytes(b"\x00\x01not a mesh")
    r = run_cli("quality", str(garbage))
    assert r.returncode == 2 and "cannot read" in r.stderr and "Traceback" not in r.stderr
