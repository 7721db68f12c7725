"""The heat solver: P1 assembly against a dense reference, convergence orders on uniform box
meshes, an eigenfunction's decay, the estimator's effectivity on an adaptive run, the command's
outputs and its typed errors."""
from __future__ import annotations

import json

import numpy as np
import pytest

import meccano
from meccano import fem
from meccano.cli import main
from meccano.heat import BoxEigenfunction, Frame, HeatOptions, Manufactured, run_heat
from meccano.heat.adapt import HeatOptionError
from meccano.heat.problems import HeatProblemError, MovingSource, check_circle

from heat_box import UniformBox


def _adaptive_box(lo, hi, level):
    return meccano.AdaptiveMesh.box(lo, hi, level)


def _dense_reference(p, t, k_node):
    n = len(p)
    K, M = np.zeros((n, n)), np.zeros((n, n))
    for e in t:
        x = p[e]
        J = np.stack([x[1] - x[0], x[2] - x[0], x[3] - x[0]], axis=1)
        vol = abs(np.linalg.det(J)) / 6
        G = np.linalg.inv(J)  # rows: gradients of lambda_1..3
        G = np.vstack([-G.sum(axis=0), G])
        K[np.ix_(e, e)] += k_node[e].mean() * vol * G @ G.T
        M[np.ix_(e, e)] += vol / 20 * (np.ones((4, 4)) + np.eye(4))
    return K, M


def test_assembly_matches_a_dense_reference_on_a_jittered_mesh():
    m = UniformBox([0, 0, 0], [2, 1, 1], 3)
    rng = np.random.default_rng(3)
    p = m.points + np.where(m.boundary[:, None], 0.0, rng.uniform(-0.04, 0.04, m.points.shape))
    k = 1.0 + p[:, 0] ** 2
    K, M = fem.assemble(p, m.tets, k)
    Kr, Mr = _dense_reference(p, m.tets, k)
    assert np.abs(K.toarray() - Kr).max() < 1e-12 * np.abs(Kr).max()
    assert np.abs(M.toarray() - Mr).max() < 1e-14 * np.abs(Mr).max()
    assert np.abs(K @ np.ones(len(p))).max() < 1e-12          # stiffness rows sum to 0
    assert M.sum() == pytest.approx(2.0, rel=1e-13)              # mass total = volume
    # Per-element coefficient, and the load vector of a linear f is M f exactly (degree 5 rule).
    kt = k[m.tets].mean(axis=1)
    K2, _ = fem.assemble(p, m.tets, kt)
    assert np.abs((K2 - K).toarray()).max() < 1e-12
    f = lambda x: 1.0 + 2 * x[:, 0] - x[:, 2]
    b = fem.load_vector(p, m.tets, f(fem.quadrature_points(p, m.tets)))
    assert np.abs(b - M @ f(p)).max() < 1e-14 * np.abs(b).max() * 100


def test_assembly_rejects_bad_input():
    m = UniformBox([0, 0, 0], [1, 1, 1], 1)
    with pytest.raises(meccano.MeccanoError, match="positive"):
        fem.assemble(m.points, m.tets, -1.0)
    with pytest.raises(meccano.MeccanoError, match="diffusion coefficient"):
        fem.assemble(m.points, m.tets, np.ones(5))
    flat = m.tets.copy()
    flat[0, 3] = flat[0, 2]
    with pytest.raises(meccano.MeccanoError, match="zero volume"):
        fem.assemble(m.points, flat)


def _uniform_errors(ns, T, lo=-0.5, hi=0.5, unit=1.0):
    out = []
    for i, n in enumerate(ns):
        m = UniformBox([lo] * 3, [hi] * 3, n)
        tau = T / 2 / 4 ** i
        o = HeatOptions(t_end=T, tau0=tau, tau_min=tau / 10, tau_max=tau, adapt=False, tol=1e9)
        run = run_heat(m, Manufactured(), Frame(np.zeros(3), unit), o)
        out.append((max(s["error_l2"] for s in run.steps), max(s["error_h1"] for s in run.steps)))
    return np.array(out)


def test_convergence_orders_on_uniform_box_meshes():
    # u = sin(pi t) exp(-10 |x|^2) on the unit box (side 1) centred at the Gaussian; h/2 and
    # tau/4 per level: L-infinity(L2) error O(h^2 + tau), L-infinity(H1) error O(h + tau).
    e = _uniform_errors((6, 12, 24), T=0.25)
    rates = np.log2(e[:-1] / e[1:])
    assert np.all((1.8 <= rates[:, 0]) & (rates[:, 0] <= 2.2)), rates
    assert np.all((0.9 <= rates[:, 1]) & (rates[:, 1] <= 1.1)), rates


def test_an_eigenfunction_decays_at_its_rate():
    m = UniformBox([-1] * 3, [1] * 3, 16)
    frame = Frame.of(m.points)
    prob = BoxEigenfunction([-1] * 3, [1] * 3)
    T = 0.05
    o = HeatOptions(t_end=T, tau0=T / 40, tau_min=T / 400, tau_max=T / 40, adapt=False, tol=1e9)
    run = run_heat(m, prob, frame, o)
    x = frame.to_local(m.points)
    _, M = fem.assemble(x, m.tets)
    u0, u = prob.initial(x), run.summary["final_u"]
    ratio = np.sqrt(u @ M @ u / (u0 @ M @ u0))
    assert ratio == pytest.approx(np.exp(-prob.rate * T), rel=0.01)
    assert len(run.steps) == 40 and run.steps[-1]["t"] == pytest.approx(T)


def test_estimator_effectivity_on_the_manufactured_problem_within_a_factor_3_over_the_whole_hump():
    # Effectivity = the running maximum of eta_space + eta_time over the true L-infinity(0, t_n;
    # L2) error of the backward-Euler (dG(0)) solution, U^k on all of (t_{k-1}, t_k]: what the
    # Eriksson-Johnson estimate bounds. With the space constant derived from the steady sines
    # (not this problem) it stays within a factor 3 over u's whole hump t in [0, 1], from
    # space- to time-dominated error (measured 1.07..2.19 at tol 0.01); with AMDiS's C0 = C1 = 1
    # the space part overestimates ~11 times and the spread is 3.8x or more.
    from meccano.cli.heat import effectivity
    from meccano.heat.estimator import KUHN_SPACE_CONSTANT

    m = _adaptive_box([-1] * 3, [1] * 3, 6)
    c = KUHN_SPACE_CONSTANT
    run = run_heat(m, Manufactured(), Frame.of(m.points), HeatOptions(t_end=1.0, tol=0.01, c0=c, c1=c))
    eff = effectivity(run.steps)
    assert eff.max() <= 3 * eff.min(), (eff.min(), eff.max())
    assert 0.8 <= eff.min() and eff.max() <= 3.0, (eff.min(), eff.max())
    assert len({s["tets"] for s in run.steps}) > 1
    assert all(s["eta_space"] <= 0.01 * 1.0001 and s["eta_time"] <= 0.01 * 1.0001 for s in run.steps)
    # The error at the time nodes alone is far smaller (backward Euler is nearly exact there
    # for this u): the estimate is not built to match it.
    assert effectivity(run.steps, "error_l2").max() > 3


def test_the_space_constant_is_the_steady_problems_overestimate():
    # The steady sines (the problem KUHN_SPACE_CONSTANT is derived from) and a skewed steady
    # solution: with C0 = C1 = 1, eta_space over the L2 error of the converged FE solution is
    # the space estimator's own effectivity, the same on two meshes; scaled by the constant it
    # is about 1 on both problems.
    from meccano.heat import SteadyPeak, SteadySines
    from meccano.heat.estimator import KUHN_SPACE_CONSTANT

    for prob, lo, hi in ((SteadySines(), 0.97, 1.03), (SteadyPeak(), 1.0, 1.25)):
        scaled = []
        for n in (6, 10):
            m = UniformBox([-1] * 3, [1] * 3, n)
            o = HeatOptions(t_end=40.0, tau0=2.0, tau_min=1.0, tau_max=2.0, adapt=False, tol=1e9)
            s = run_heat(m, prob, Frame(np.zeros(3), 1.0), o).steps[-1]
            assert s["eta_time"] < 1e-6 * s["eta_space"]  # converged: no time error left
            scaled.append(KUHN_SPACE_CONSTANT * s["eta_space"] / s["error_l2"])
        assert all(lo <= r <= hi for r in scaled), (prob.name, scaled)


def test_options_are_checked_before_any_work():
    for bad in ({"tol": -1.0}, {"tau0": 0.0}, {"tau_min": 0.5, "tau0": 0.01}, {"shrink": 1.5}, {"marking": "x"},
                {"theta": 0.5}, {"theta_coarsen": 0.95}, {"bisections": 0}, {"t_end": float("nan")}):
        with pytest.raises(HeatOptionError):
            HeatOptions(**bad).resolved()


def test_a_source_circle_leaving_the_solid_is_refused():
    m = UniformBox([-1] * 3, [1] * 3, 4)
    prob = MovingSource([0.0, 0.0, 0.0], 1.5, 0.1, 100.0, np.pi, [0, 0, 1])
    with pytest.raises(HeatProblemError, match="outside"):
        check_circle(prob, m.points, m.tets, m.boundary, margin=0.2)


def test_cli_typed_errors_write_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["heat", str(tmp_path / "none.vtu"), "--out", str(out)]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["heat", "data/surfaces/stanford-bunny.obj", "--out", str(out), "--tol", "-1"]) == 2
    assert "--tol" in capsys.readouterr().err
    # A plain tetrahedral mesh from another generator has no forest to adapt.
    m = UniformBox([0, 0, 0], [1, 1, 1], 2)
    plain = tmp_path / "plain.vtu"
    meccano.io.write_tet_mesh(plain, m.points, m.tets)
    assert main(["heat", str(plain), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "forest" in err or "meccano.load" in err
    assert not out.exists()


def test_cli_writes_the_report_the_vtus_and_the_pictures(tmp_path, monkeypatch):
    import meccano.cli.heat as heat_cli

    (tmp_path / "box.obj").write_text("")  # the surface is not read: the mesh comes from below
    monkeypatch.setattr(heat_cli, "load_mesh", lambda *a: _adaptive_box([0.0] * 3, [2.0] * 3, 6))
    out = tmp_path / "out"
    assert main(["heat", str(tmp_path / "box.obj"), "--out", str(out), "--problem", "manufactured", "--t-end", "0.6",
                 "--tol", "0.2", "--save-interval", "0.3", "--quiet"]) == 0
    rep = json.loads((out / "report.json").read_text())
    keys = {"t", "tau", "nodes", "tets", "eta_space", "eta_time", "eta_coarsen", "min_q1", "mean_q1", "pct_q1_below_0.1",
            "pct_q1_below_0.2", "pct_q1_below_0.3", "cg_iterations", "assemble_s", "solve_s", "estimate_s", "adapt_s",
            "error_l2", "error_h1", "error_l2_interval"}
    assert all(set(s) == keys for s in rep["steps"])
    assert rep["steps"][-1]["t"] == pytest.approx(0.6)
    assert any(abs(s["t"] - 0.5) < 1e-12 for s in rep["steps"])  # lands on the snapshot time
    pvd = (out / "heat.pvd").read_text()
    vtus = sorted(out.glob("heat_*.vtu"))
    assert len(vtus) == pvd.count("<DataSet") >= 3
    import meshio

    last = meshio.read(vtus[-1])
    assert {"u"} <= set(last.point_data) and {"q1", "level"} <= set(last.cell_data)
    for png in ("fig6_quality.png", "fig7_cuts.png", "fig8_low_quality.png", "fig9_q1_curves.png", "mesh_size.png"):
        assert (out / png).stat().st_size > 10_000


class _RefusingMesh:
    """An AdaptiveMesh whose refine / coarsen raise ``error`` (and change nothing)."""

    def __init__(self, mesh, error):
        self._mesh, self._error, self.calls = mesh, error, 0

    def __getattr__(self, name):
        return getattr(self._mesh, name)

    def refine(self, marks, data=None):
        self.calls += 1
        raise self._error

    coarsen = refine


def test_the_loop_takes_an_adapt_refusal_and_nothing_else():
    # An adapt the mesh's local repair cannot keep valid raises UntanglingError (a
    # MeccanoError) and leaves the mesh unchanged: the loop takes the step on the current
    # mesh. Any other error from the mesh is a bug the loop must not hide.
    assert issubclass(meccano.UntanglingError, meccano.MeccanoError)
    o = HeatOptions(t_end=0.03, tol=0.02)
    m = _RefusingMesh(_adaptive_box([-1] * 3, [1] * 3, 6), meccano.UntanglingError("left inverted"))
    run = run_heat(m, Manufactured(), Frame.of(m.points), o)
    assert m.calls > 0 and run.steps[-1]["t"] == pytest.approx(0.03)
    assert {s["tets"] for s in run.steps} == {len(m.tets)}
    m = _RefusingMesh(_adaptive_box([-1] * 3, [1] * 3, 6), meccano.MeccanoError("some other failure"))
    with pytest.raises(meccano.MeccanoError, match="some other failure"):
        run_heat(m, Manufactured(), Frame.of(m.points), o)


@pytest.mark.parametrize("field, zero", [(lambda p: 1.0 + p @ [0.5, -2.0, 0.25], True),
                                          (lambda p: np.sin(3 * p[:, 0]) * np.exp(p[:, 1] * p[:, 2]), False)])
def test_the_coarsening_term_is_the_l2_norm_of_what_the_injection_loses(field, zero):
    # Reference: refining the coarsened mesh with the same marks gives the fine mesh back, and
    # the refinement's midpoint transfer is the coarse field evaluated at the fine nodes, exactly
    # (the data is shifted by 1 so the mesh does not restore the removed nodes' old values).
    from meccano.heat.estimator import coarsening_error

    m = meccano.AdaptiveMesh.box([-1.0] * 3, [1.0] * 3, 6)
    marks = (np.linalg.norm(m.points[m.tets].mean(axis=1) - [0.3, -0.2, 0.1], axis=1) < 0.6).astype(np.int64) * 3
    initial = m.leaf_of_tet.copy()
    m.refine(marks)
    u = field(m.points)
    fine_points, fine_tets, fine_keys, fine_unit = m.points.copy(), m.tets.copy(), m.node_keys.copy(), m.unit.copy()
    fine_leaves = m.leaf_of_tet.copy()
    _, M = fem.assemble(fine_points, fine_tets, 1.0)
    uc = m.coarsen(m.generations_below(initial), data=u)
    e = coarsening_error(fine_unit, fine_keys, fine_leaves, M, u, m.unit, m.node_keys, np.asarray(m.tets, dtype=np.int64),
                         m.leaf_of_tet, uc)
    back = m.refine(marks, data=uc + 1.0) - 1.0
    assert np.array_equal(m.node_keys, fine_keys) and np.array_equal(m.tets, fine_tets)
    d = u - back
    ref = float(np.sqrt(d @ (M @ d)))
    if zero:
        assert e < 1e-12 and ref < 1e-12
    else:
        assert ref > 1e-3 and abs(e - ref) <= 1e-9 * ref


class _OffCentreBump(Manufactured):
    """u0 = exp(-10 |x - c|^2) with c off the box's centre; no source."""

    def initial(self, x):
        return self._e(x)[1]

    def source(self, x, t):
        return np.zeros(len(x))


def _initial_adaptation(mesh, problem, **kw):
    from meccano.heat.adapt import _initial_adaptation, _level_floor
    from meccano.heat.marking import Marking

    o = HeatOptions(**kw).resolved()
    floor = _level_floor(mesh)
    return _initial_adaptation(mesh, problem, Frame.of(mesh.points), o, Marking(), floor, lambda: None)


def test_the_initial_adaptation_refines_where_u0_varies_until_it_is_resolved():
    from meccano.heat.estimator import interpolation_error2

    c = np.array([0.4, -0.3, 0.2])
    m = _adaptive_box([-1] * 3, [1] * 3, 6)
    floor, done = _initial_adaptation(m, _OffCentreBump(centre=c))
    assert done["rounds"] >= 1 and done["tets_after"] > done["tets_before"] == 384
    lev = np.asarray(m.level)
    x = np.asarray(m.points)[np.asarray(m.tets)].mean(axis=1)
    far = np.linalg.norm(x - c, axis=1) > 1.2
    # Marked elements go 3 bisections down (level 9); where u0 is flat only conformity's
    # closure reaches; where it varies, everything was marked.
    assert far.any() and (lev[far] < 9).all()
    assert (lev[np.linalg.norm(x - c, axis=1) < 0.3] >= 9).all()
    # Resolved: the relative interpolation error is under the option's bound, and the floor is
    # still the given mesh's level (6) everywhere.
    pts, tets = np.asarray(m.points), np.asarray(m.tets, dtype=np.int64)
    qp = fem.quadrature_points(pts, tets)
    e2, n2 = interpolation_error2(pts, tets, qp, _OffCentreBump(centre=c).initial(pts), _OffCentreBump(centre=c).initial(qp))
    assert np.sqrt(e2.sum() / n2) <= 0.3
    assert np.allclose(floor, 6.0)
    # A mesh that already resolves u0 to the bound is left alone; so is zero data.
    m2 = _adaptive_box([-1] * 3, [1] * 3, 6)
    _, done2 = _initial_adaptation(m2, _OffCentreBump(centre=c), initial_resolution=0.9)
    assert done2["rounds"] == 0 and len(m2.tets) == 384
    _, done3 = _initial_adaptation(m2, _ZeroData())
    assert done3["rounds"] == 0 and done3["relative_error"] == {}
    # The source counts only with initial_source (u0 = 0 here, f(., 0) a Gaussian).
    _, done4 = _initial_adaptation(m2, Manufactured(centre=c))
    assert done4["rounds"] == 0
    _, done5 = _initial_adaptation(m2, Manufactured(centre=c), initial_source=True)
    assert done5["rounds"] >= 1 and len(m2.tets) > 384


class _ZeroData(Manufactured):
    def initial(self, x):
        return np.zeros(len(x))

    def source(self, x, t):
        return np.zeros(len(x))


def test_coarsening_by_the_element_indicator_lets_the_mesh_shrink_as_u_decays():
    # u = sin(pi t) g(x) grows to t = 0.5 and decays back to 0 at t = 1. With the element's own
    # indicator (AMDiS's and ALBERTA's ES marking) the mesh refined for the peak goes back down;
    # with the coarse-ancestor prediction (16x the residual part) it stays near its peak size.
    from meccano.heat.estimator import KUHN_SPACE_CONSTANT as c

    final = {}
    for by in ("element", "predicted"):
        m = _adaptive_box([-1] * 3, [1] * 3, 6)
        run = run_heat(m, Manufactured(), Frame.of(m.points),
                       HeatOptions(t_end=1.0, tol=0.02, c0=c, c1=c, coarsen_by=by, initial_adapt=False))
        tets = [s["tets"] for s in run.steps]
        final[by] = (tets[-1], max(tets))
    assert final["element"][0] <= 0.25 * final["element"][1], final
    assert final["predicted"][0] > 0.5 * final["predicted"][1], final
