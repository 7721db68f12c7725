"""meccano.tspline and `meccano tspline`: the basis against scipy's B-splines, Bezier extraction,
linear precision, validity after repair on a bundled surface, the exports, bad input."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest
from scipy.interpolate import BSpline, NdBSpline

import meccano
from meccano.tspline import TSplineInputError, evaluate_bezier, vtk_hex_order, write_bezier_vtu, write_npz

DATA = Path(__file__).resolve().parent.parent / "data" / "surfaces"


def kuhn_cube(n):
    """A structured Kuhn mesh of the unit cube: n^3 cubes, 6 positive tetrahedra each.
    Returns (nodes #P x 3, tets #T x 4)."""
    g = np.arange(n + 1)
    P = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3) / n
    vid = lambda i, j, k: (i * (n + 1) + j) * (n + 1) + k
    T = []
    for i in range(n):
        for j in range(n):
            for k in range(n):
                c = [vid(i + (m & 1), j + ((m >> 1) & 1), k + ((m >> 2) & 1)) for m in range(8)]
                T += [[c[0], c[1], c[3], c[7]], [c[0], c[5], c[1], c[7]], [c[0], c[3], c[2], c[7]],
                      [c[0], c[2], c[6], c[7]], [c[0], c[4], c[5], c[7]], [c[0], c[6], c[4], c[7]]]
    return P, np.array(T, dtype=np.int64)


def rebuild(data, x):
    """The T-spline from its export alone (anchors' knot vectors and control points), with
    scipy's B-splines: S(x) = sum_a P_a B_a(x) / sum_a B_a(x) and sum_a B_a(x), at points x in
    the parametric units."""
    knots, ctrl = data["knots"], data["anchor_control"]
    num = np.zeros((len(x), 3))
    den = np.zeros(len(x))
    for kv, p in zip(knots, ctrl):
        b = np.ones(len(x))
        for d in range(3):
            f = BSpline.basis_element(kv[d], extrapolate=False)(x[:, d])
            b *= np.nan_to_num(f)
        num += b[:, None] * p
        den += b
    return num / den[:, None], den


def random_local_points(data, rng, per=2):
    """Random points inside every 5th Bezier element: (element ids, local coords, parametric points)."""
    box = data["param_box"]
    ids = np.repeat(np.arange(0, len(box), 5), per)
    s = rng.uniform(0.02, 0.98, (len(ids), 3))
    x = box[ids, :3] + s * (box[ids, 3:] - box[ids, :3])
    return ids, s, x


@pytest.fixture(scope="module")
def uniform_spline():
    """A meccano of a nonlinear solid on a uniform 4 x 4 x 4 Kuhn mesh, in other units."""
    P, T = kuhn_cube(4)
    X = np.c_[2 + 3 * P[:, 0] + 0.2 * np.sin(2 * P[:, 1]), P[:, 1] + 0.1 * P[:, 2] ** 2, 1.5 * P[:, 2] + 0.1 * P[:, 0] * P[:, 1]]
    return meccano.tspline(X, parametric=100 * P - 7, tets=T)


def test_uniform_octree_basis_is_scipys_tensor_product_bspline(uniform_spline):
    d = uniform_spline.data
    assert set(np.unique(d["leaf_level"])) == {2}
    h = 100 / 4
    t = np.r_[[-7.0] * 3, -7 + h * np.arange(5), [93.0] * 3]  # open knot vector in the parametric units
    # Each function is a consecutive window of the open vector: its index along each axis.
    idx = np.array([[np.flatnonzero([np.allclose(t[j:j + 5], kv[a]) for j in range(len(t) - 4)])[0] for a in range(3)]
                    for kv in d["knots"]])
    assert len(np.unique(idx, axis=0)) == len(idx) == 7 ** 3
    c = np.zeros((7, 7, 7, 3))
    c[idx[:, 0], idx[:, 1], idx[:, 2]] = d["anchor_control"]
    nd = NdBSpline((t, t, t), c, 3)
    rng = np.random.default_rng(0)
    x = rng.uniform(-7, 93, (400, 3))
    s, den = rebuild(d, x)
    np.testing.assert_allclose(den, 1.0, atol=1e-12)  # a partition of unity
    np.testing.assert_allclose(s, nd(x), atol=1e-12)
    # Each blending function against scipy's design matrix of the tensor product.
    dm = NdBSpline.design_matrix(x, (t, t, t), 3).toarray()
    for a in range(0, len(idx), 17):
        b = np.ones(len(x))
        for k in range(3):
            b *= np.nan_to_num(BSpline.basis_element(d["knots"][a][k], extrapolate=False)(x[:, k]))
        col = (idx[a, 0] * 7 + idx[a, 1]) * 7 + idx[a, 2]
        np.testing.assert_allclose(b, dm[:, col], atol=1e-12)


def test_an_affine_box_is_reproduced_exactly():
    P, T = kuhn_cube(3)
    A = np.array([[40.0, 2.0, 0.0], [0.0, 10.0, 1.0], [0.5, 0.0, 30.0]])
    X = P @ A.T + np.array([1000.0, -5.0, 3.0])
    r = meccano.tspline(X, parametric=0.01 * P + 5.0, tets=T)
    assert r.report["fit_max_rel"] < 1e-12
    rng = np.random.default_rng(1)
    ids, s, x = random_local_points(r.data, rng, per=4)
    y = evaluate_bezier(r.control_points[ids], r.weights[ids], s[:, None, :])[:, 0]
    u = (x - 5.0) / 0.01
    np.testing.assert_allclose(y, u @ A.T + np.array([1000.0, -5.0, 3.0]), atol=1e-12 * 1000)
    sj = r.data["sj_min"]
    assert r.report["negative_cells"] == 0 and np.ptp(sj) < 1e-12


def curved_map_with_moved_nodes(P):
    """A curved map of the Kuhn cube's nodes P, and P with the inner nodes moved off the anchors."""
    rng = np.random.default_rng(3)
    Pm = P.copy()
    inner = np.all((P > 0) & (P < 1), axis=1)
    Pm[inner] += rng.uniform(-0.04, 0.04, (inner.sum(), 3))
    Xc = np.c_[P[:, 0] + 0.3 * np.sin(2 * P[:, 0]) + 0.2 * P[:, 1] ** 3, P[:, 1] + 0.3 * P[:, 2] ** 2, P[:, 2] * (1 + P[:, 0] ** 2)]
    return Xc, Pm


def test_least_squares_fit_reproduces_an_affine_box_and_does_not_raise_the_node_residual():
    P, T = kuhn_cube(3)
    A = np.array([[40.0, 2.0, 0.0], [0.0, 10.0, 1.0], [0.5, 0.0, 30.0]])
    X = P @ A.T + np.array([1000.0, -5.0, 3.0])
    r = meccano.tspline(X, parametric=P, tets=T, fit="least-squares")
    assert r.report["fit"] == "least-squares" and r.report["fit_max_rel"] < 1e-12
    # A curved map with moved inner nodes (off the anchors): least squares over the interpolation
    # rows and the nodes, started from the interpolant, never has a larger squared node residual.
    Xc, Pm = curved_map_with_moved_nodes(P)
    ri = meccano.tspline(Xc, parametric=Pm, tets=T, repair=False)
    rl = meccano.tspline(Xc, parametric=Pm, tets=T, repair=False, fit="least-squares")
    assert rl.report["cells"] == ri.report["cells"]
    assert rl.report["fit_rms_abs"] < 0.9 * ri.report["fit_rms_abs"]
    with pytest.raises(TSplineInputError, match="fit must be"):
        meccano.tspline(X, parametric=P, tets=T, fit="spline")
    with pytest.raises(TSplineInputError, match="refine_fit"):
        meccano.tspline(X, parametric=P, tets=T, refine_fit=-1)


def test_faired_fit_keeps_the_node_error_within_its_tolerance_and_affine_maps_exact():
    P, T = kuhn_cube(3)
    A = np.array([[40.0, 2.0, 0.0], [0.0, 10.0, 1.0], [0.5, 0.0, 30.0]])
    X = P @ A.T + np.array([1000.0, -5.0, 3.0])
    # The thin-plate fairing energy vanishes on affine maps: the box stays exact at any weight.
    for lam in (0.0, 1e-2):
        r = meccano.tspline(X, parametric=P, tets=T, fit="faired", fairing=lam)
        assert r.report["fit"] == "faired" and r.report["fit_max_rel"] < 1e-12
    # A curved map with moved inner nodes: the weight found by the search keeps the node error
    # within the tolerance asked for, and a tighter tolerance gives a smaller weight.
    Xc, Pm = curved_map_with_moved_nodes(P)
    loose = meccano.tspline(Xc, parametric=Pm, tets=T, repair=False, fit="faired", fit_tolerance=(0.02, 0.01))
    tight = meccano.tspline(Xc, parametric=Pm, tets=T, repair=False, fit="faired", fit_tolerance=(0.005, 0.002))
    for r, (tmax, trms) in ((loose, (0.02, 0.01)), (tight, (0.005, 0.002))):
        assert 0 < r.report["fairing"] and r.report["fit_max_rel"] <= tmax and r.report["fit_rms_rel"] <= trms
    assert tight.report["fairing"] < loose.report["fairing"]
    with pytest.raises(TSplineInputError, match="fairing"):
        meccano.tspline(X, parametric=P, tets=T, fit="faired", fairing=-1)
    with pytest.raises(TSplineInputError, match="fit_tolerance"):
        meccano.tspline(X, parametric=P, tets=T, fit="faired", fit_tolerance=(0.01, 0))


def test_quality_optimisation_lifts_the_scaled_jacobian_within_the_fit_tolerance():
    P, T = kuhn_cube(3)
    Xc, Pm = curved_map_with_moved_nodes(P)
    tol = (0.02, 0.005)
    base = meccano.tspline(Xc, parametric=Pm, tets=T, fit_tolerance=tol, quality_target=0)
    # A target above most elements' scaled Jacobian, so that the optimisation has work to do.
    opt = meccano.tspline(Xc, parametric=Pm, tets=T, fit_tolerance=tol, quality_target=0.95)
    sj0, sj1 = base.data["sj_centre"], opt.data["sj_centre"]
    assert (sj0 < 0.95).mean() > 0.2 and opt.report["quality"]["moved"] > 0
    assert np.minimum(sj1, 0.95).mean() > np.minimum(sj0, 0.95).mean() + 0.01
    rep = opt.report
    assert rep["negative_cells"] == 0 and rep["fit_max_rel"] <= tol[0] and rep["fit_rms_rel"] <= tol[1]
    with pytest.raises(TSplineInputError, match="quality_target"):
        meccano.tspline(Xc, parametric=Pm, tets=T, quality_target=1.5)
    with pytest.raises(TSplineInputError, match="quality_steps"):
        meccano.tspline(Xc, parametric=Pm, tets=T, quality_steps=-1)


@pytest.fixture(scope="module")
def spot(tmp_path_factory):
    """A bundled surface's meccano mesh (nefertiti at the default tolerance, 16k elements) written
    by `meccano mesh`, and its T-spline."""
    path = tmp_path_factory.mktemp("ts") / "nefertiti.vtu"
    s = meccano.read_surface(DATA / "nefertiti.obj", self_intersections=False)
    m = meccano.mesh(s.vertices, s.faces)
    meccano.io.write_tet_mesh(path, m.points, m.tets, point_data={"parametric": m.parametric})
    return path, meccano.tspline(path)


def test_default_tspline_has_positive_jacobian_at_every_gauss_point_and_fits_within_tolerance(spot):
    path, r = spot
    rep = r.report
    # The default runs the quality optimisation.
    assert rep["quality"]["steps"] > 0
    assert rep["negative_cells"] == 0
    assert rep["cells"] < rep["bezier_elements"] + 1 and rep["control_points"] >= rep["anchors"]
    # An independent check of the export: det J by central differences at the 4^3 Gauss points
    # of the 1500 elements the engine found worst and of 500 others at random.
    d = r.data
    g = (np.polynomial.legendre.leggauss(4)[0] + 1) / 2
    gp = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    order = np.argsort(d["det_min"] * np.prod(d["param_box"][:, 3:] - d["param_box"][:, :3], axis=1))
    pick = np.r_[order[:1500], np.random.default_rng(4).choice(order[1500:], 500, replace=False)]
    cp, w = r.control_points[pick], r.weights[pick]
    cols = []
    for k in range(3):
        e = np.zeros(3); e[k] = 1e-6
        loc = np.broadcast_to(gp, (len(cp),) + gp.shape)
        cols.append(evaluate_bezier(cp, w, loc + e) - evaluate_bezier(cp, w, loc - e))
    det = np.linalg.det(np.stack(cols, -1))
    assert (det.min(axis=1) > 0).all()
    # Fit at the mesh nodes within the default tolerance (max 1 %, RMS 0.1 % of the diagonal), the
    # errors recomputed here from the export: each node evaluated in the element holding it.
    assert rep["fit_max_rel"] <= 0.01 and rep["fit_rms_rel"] <= 0.001
    import meshio

    m = meshio.read(path)
    U = np.asarray(m.point_data["parametric"], float)[:, :3]
    pb = d["param_box"]
    rng = np.random.default_rng(5)
    nodes = rng.choice(len(U), 400, replace=False)
    inside = np.all((U[nodes, None, :] >= pb[None, :, :3] - 1e-12) & (U[nodes, None, :] <= pb[None, :, 3:] + 1e-12), -1)
    elem = inside.argmax(1)
    loc = (U[nodes] - pb[elem, :3]) / (pb[elem, 3:] - pb[elem, :3])
    y = evaluate_bezier(r.control_points[elem], r.weights[elem], loc[:, None, :])[:, 0]
    err = np.linalg.norm(y - m.points[nodes], axis=1)
    assert err.max() <= 0.01 * rep["diagonal"] * (1 + 1e-9)
    np.testing.assert_allclose(err, r.data["node_errors"][nodes], atol=1e-9 * rep["diagonal"])


def test_bezier_extraction_reproduces_the_tspline_on_an_adaptive_tmesh(spot):
    _, r = spot
    d = r.data
    assert len(np.unique(d["leaf_level"])) > 2  # adaptive, with T-junctions
    rng = np.random.default_rng(2)
    ids, s, x = random_local_points(d, rng)
    y = evaluate_bezier(r.control_points[ids], r.weights[ids], s[:, None, :])[:, 0]
    z, _ = rebuild(d, x)
    np.testing.assert_allclose(y, z, atol=1e-12 * r.report["diagonal"])
    # The extraction operators give the same Bezier points: Q_k = sum_a C_ak P_a / w_k.
    off, fn, ops = d["ext_offsets"], d["ext_funcs"], d["ext_ops"]
    for e in ids[:50]:
        rows = ops[off[e]:off[e + 1]]
        C = np.einsum("ri,rj,rk->rkji", rows[:, 0], rows[:, 1], rows[:, 2]).reshape(len(rows), 64)
        wk = C.sum(0)
        np.testing.assert_allclose(wk, r.weights[e], atol=1e-13)
        np.testing.assert_allclose(C.T @ d["anchor_control"][fn[off[e]:off[e + 1]]] / wk[:, None], r.control_points[e],
                                   atol=1e-12 * r.report["diagonal"])


def test_exports_npz_and_bezier_vtu(spot, tmp_path):
    _, r = spot
    write_npz(tmp_path / "s.npz", r)
    z = np.load(tmp_path / "s.npz")
    n = len(r.weights)
    assert z["control_points"].shape == (n, 64, 3) and z["param_box"].shape == (n, 6) and z["weights"].shape == (n, 64)
    for k in ("anchors", "knots", "anchor_control_points", "extraction_offsets", "extraction_functions", "extraction_operators"):
        assert k in z.files
    write_bezier_vtu(tmp_path / "s.vtu", r)
    text = (tmp_path / "s.vtu").read_text()
    assert 'NumberOfCells="%d"' % n in text and "scaled_jacobian_min" in text and "level" in text


def test_vtk_reads_the_bezier_hexahedra_in_our_point_order(uniform_spline, tmp_path):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    write_bezier_vtu(tmp_path / "u.vtu", uniform_spline)
    rd = vtk.vtkXMLUnstructuredGridReader()
    rd.SetFileName(str(tmp_path / "u.vtu"))
    rd.Update()
    grid = rd.GetOutput()
    assert grid.GetNumberOfCells() == len(uniform_spline.weights)
    assert grid.GetCellType(0) == 79
    rng = np.random.default_rng(3)
    s = rng.uniform(0, 1, (5, 3))
    want = evaluate_bezier(uniform_spline.control_points[:3], uniform_spline.weights[:3], np.broadcast_to(s, (3, 5, 3)))
    for c in range(3):
        cell = grid.GetCell(c)
        for q in range(5):
            x = [0.0, 0.0, 0.0]
            wts = [0.0] * cell.GetNumberOfPoints()
            cell.EvaluateLocation(vtk.mutable(0), list(s[q]), x, wts)
            np.testing.assert_allclose(x, want[c, q], atol=1e-10)
    assert sorted(vtk_hex_order(3)) == list(range(64))


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "meccano", "tspline", *map(str, args)], capture_output=True, text=True)


def test_cli_writes_the_outputs_and_the_report(tmp_path):
    P, T = kuhn_cube(3)
    X = np.c_[P[:, 0] + 0.1 * P[:, 1] ** 2, P[:, 1], P[:, 2] * (1 + 0.2 * P[:, 0])]
    path = tmp_path / "m.vtu"
    meccano.io.write_tet_mesh(path, X, T, point_data={"parametric": P})
    out = run_cli(path, "-o", tmp_path / "s.vtu", "--npz", tmp_path / "s.npz", "--report", tmp_path / "r.json",
                  "--png", tmp_path / "p")
    assert out.returncode == 0, out.stderr
    for k in ("tmesh", "surface", "jacobian"):
        assert (tmp_path / f"p_{k}.png").stat().st_size > 10000
    rep = json.loads((tmp_path / "r.json").read_text())
    for k in ("cells", "anchors", "control_points", "levels", "min_scaled_jacobian_centre", "mean_scaled_jacobian_centre",
              "min_scaled_jacobian_gauss", "mean_scaled_jacobian_gauss", "negative_cells_before_repair", "negative_cells",
              "pct_sj_below_0.5", "fit_max_abs", "fit_rms_abs", "fit_max_rel", "fit_rms_rel", "times"):
        assert k in rep
    assert (tmp_path / "s.npz").exists() and (tmp_path / "s.vtu").exists()
    assert rep["quality"]["steps"] >= 0  # the default runs the quality optimisation
    # Without it, least squares does not raise the interpolant's node error.
    out = run_cli(path, "-o", tmp_path / "i.vtu", "--no-quality", "--report", tmp_path / "i.json")
    assert out.returncode == 0, out.stderr
    ri = json.loads((tmp_path / "i.json").read_text())
    assert "quality" not in ri
    out = run_cli(path, "-o", tmp_path / "l.vtu", "--fit", "least-squares", "--no-quality", "--report", tmp_path / "l.json")
    assert out.returncode == 0, out.stderr
    rl = json.loads((tmp_path / "l.json").read_text())
    assert rl["fit"] == "least-squares" and rl["fit_rms_abs"] <= ri["fit_rms_abs"] * (1 + 1e-9)
    out = run_cli(path, "-o", tmp_path / "y.vtu", "--quality-target", "1.5")
    assert out.returncode == 2 and "quality_target" in out.stderr and "Traceback" not in out.stderr
    out = run_cli(path, "-o", tmp_path / "x.vtu", "--refine-fit", "-1")
    assert out.returncode == 2 and "--refine-fit" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "x.vtu").exists()


def test_bad_meshes_are_typed_errors(tmp_path):
    P, T = kuhn_cube(2)
    X = P * 2.0
    # No parametric coordinates.
    meccano.io.write_tet_mesh(tmp_path / "plain.vtu", X, T)
    with pytest.raises(TSplineInputError, match="parametric"):
        meccano.tspline(tmp_path / "plain.vtu")
    out = run_cli(tmp_path / "plain.vtu", "-o", tmp_path / "o.vtu")
    assert out.returncode == 2 and "parametric" in out.stderr and "Traceback" not in out.stderr
    # An inverted parameterization: one inner node pushed through its neighbours.
    Pi = P.copy()
    Pi[[13, 14]] = Pi[[14, 13]]  # the centre and the top face's centre swapped
    a, b, c, e = (Pi[T[:, k]] for k in range(4))
    assert (np.einsum("ij,ij->i", np.cross(b - a, c - a), e - a) < 0).any()
    with pytest.raises(meccano.MeccanoError, match="inverted"):
        meccano.tspline(X, parametric=Pi, tets=T)
    # A meccano that is not one cube (as a genus > 0 solid's polycube).
    keep = T[~np.isin(T, [0]).any(1)]
    with pytest.raises(meccano.MeccanoError, match="genus"):
        meccano.tspline(X, parametric=P, tets=keep)
    assert not (tmp_path / "o.vtu").exists()
