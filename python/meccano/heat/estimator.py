"""The Eriksson-Johnson residual estimator for backward Euler and P1 elements, assembled from
the Rust core's element pieces (:func:`meccano.fem.estimator_pieces`).

For the L-infinity(L2) norm (the default, as ALBERTA's heat demo), with ALBERTA's and AMDiS's
mesh size h_T = (6 |T|)^(1/3) (and h_F from the mean of its two elements' volumes):
  eta_T^2 = C0^2 h_T^4 ||f - (U - U_old)/tau||^2_T + C1^2 sum_F h_F^3 ||[k grad U . n]||^2_F / 2,
  eta_space = (sum_T eta_T^2)^(1/2),  eta_time = C3 ||U - U_old||_{L2},
  coarsening indicator eta_c,T^2 = C2^2 (eta_T^2 of the coarse ancestor predicted by h -> 2h).
The bound it gives (Eriksson-Johnson, for the backward-Euler = dG(0) solution, U^k on all of
(t_{k-1}, t_k]): sup_{t <= t_n} ||u(t) - U(t)|| <~ eta_0 + max_{k <= n} (eta_space,k + eta_time,k).
With norm="energy" the weights are h_T^2 and h_F (the energy-norm estimator).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import fem

# The space part's constant (C0 = C1) for meshes of Kuhn-type tetrahedra (the Kuhn cube's 6 and
# their bisection descendants: the box and every refinement of it), derived once from a problem
# that is not the benchmark's: the steady -Laplace u = f with u = prod sin(pi (x_i + 1) / 2) on
# [-1, 1]^3 (:class:`.problems.SteadySines`). With C0 = C1 = 1 (AMDiS's and ALBERTA's default)
# eta_space there is 10.66-10.85 times the L2 error on 4, 6, 8, 12, 16, 24 cubes a side (no
# drift: the constant is the interpolation and stability constants of the theorem for these
# element shapes, not a property of u). On the skewed SteadyPeak the same C gives 1.09-1.18,
# on the Gaussian frozen at its peak 1.03-1.35 (6-24 cubes; 2.3 on 4 cubes, where h = 0.5 does
# not resolve its width). Eriksson and Johnson's theorem leaves the constants uncomputed.
KUHN_SPACE_CONSTANT = 1.0 / 10.8


@dataclass
class Estimate:
    eta2: np.ndarray          # per element, squared space indicator
    coarsen2: np.ndarray      # per element, squared coarsening indicator
    eta_space: float
    eta_time: float


def estimate(points, tets, u, u_old, tau, f_at_points, *, k=1.0, norm="l2", c0=1.0, c1=1.0, c2=1.0, c3=1.0) -> Estimate:
    p = fem.estimator_pieces(points, tets, u, u_old, tau, f_at_points, k=k, norm=norm)
    eta2 = c0 ** 2 * p["residual"] + c1 ** 2 * p["jump"]
    return Estimate(eta2, c2 ** 2 * p["coarsen"], float(np.sqrt(eta2.sum())), float(c3 * np.sqrt(p["time"].sum())))


def interpolation_error2(points, tets, qpoints, at_points, at_qpoints):
    """#T: ||g - I g||^2_{L2(T)} by the degree-5 rule, I g the P1 interpolant of g (``at_points``:
    g at the nodes; ``at_qpoints``: g at ``qpoints``, the mesh's quadrature points). Also returns
    ||g||^2_{L2} by the same rule."""
    vol, _ = fem.gradients(points, tets, np.zeros(len(points)))
    wv, d, ex = _p1_difference(vol, tets, at_points, at_qpoints)
    return (wv * d ** 2).sum(axis=1), float((wv * ex ** 2).sum())


def _p1_difference(vol, tets, at_points, at_qpoints):
    """The degree-5 rule's weights (#T by NQ: volume x weight), the P1 field ``at_points`` minus
    g ``at_qpoints`` at the quadrature points, and g there (both #T by NQ)."""
    bary, w = fem.QUADRATURE_BARYCENTRIC, fem.QUADRATURE_WEIGHTS
    ex = np.asarray(at_qpoints, dtype=np.float64).reshape(len(tets), -1)
    d = np.asarray(at_points, dtype=np.float64)[tets] @ bary.T - ex
    return vol[:, None] * w[None, :], d, ex


def errors(points, tets, u, problem, t, qpoints):
    """(L2 error, H1-seminorm error) of the P1 field u against problem.exact at time t, by the
    degree-5 rule."""
    vol, grad = fem.gradients(points, tets, u)
    wv, d, _ = _p1_difference(vol, tets, u, problem.exact(qpoints, t))
    l2 = np.sqrt((wv * d ** 2).sum())
    gex = problem.exact_gradient(qpoints, t).reshape(len(tets), -1, 3)
    dg = grad[:, None, :] - gex
    h1 = np.sqrt((wv * np.einsum("tqk,tqk->tq", dg, dg)).sum())
    return float(l2), float(h1)


def coarsening_error(fine_unit, fine_keys, fine_leaves, fine_mass, u_fine, coarse_unit, coarse_keys, coarse_tets,
                     coarse_leaves, u_coarse):
    """||U - I U||_L2 on the fine mesh: the error a coarsening's injection makes (Eriksson-Johnson's
    coarsening term, ALBERTA's C2 term). I U, the coarse P1 field, is evaluated at every fine node:
    a node the coarsening kept has its own value; a removed one lies in a coarse element the
    coarsening made (a forest leaf that was not one before), located in the meccano's unit cube
    where the forest's meshes are nested, and takes the coarse field's value there. Exact for the
    box; on a surface mesh the unit positions of boundary nodes slid by a repair make the nesting
    (and this value) approximate."""
    from scipy.spatial import cKDTree

    fk = np.ascontiguousarray(fine_keys, dtype=np.int64)
    ck = np.ascontiguousarray(coarse_keys, dtype=np.int64)
    view = lambda a: a.view([("", a.dtype)] * a.shape[1]).ravel()  # noqa: E731 (rows as records)
    order = np.argsort(view(ck), kind="stable")
    pos = np.minimum(np.searchsorted(view(ck)[order], view(fk)), len(ck) - 1)
    kept = view(ck)[order][pos] == view(fk)
    iu = np.empty(len(fk))
    iu[kept] = u_coarse[order[pos[kept]]]
    gone = np.flatnonzero(~kept)
    if len(gone):
        made = np.flatnonzero(~np.isin(coarse_leaves, fine_leaves))
        cand_tets = coarse_tets[made] if len(made) else coarse_tets
        corners = coarse_unit[cand_tets]  # C x 4 x 3
        k = min(8, len(cand_tets))
        _, cand = cKDTree(corners.mean(axis=1)).query(fine_unit[gone], k=k)
        cand = cand.reshape(len(gone), k)
        a = corners[cand]  # G x k x 4 x 3
        p = fine_unit[gone][:, None, :]
        e1, e2, e3 = a[:, :, 1] - a[:, :, 0], a[:, :, 2] - a[:, :, 0], a[:, :, 3] - a[:, :, 0]
        q = p - a[:, :, 0]
        det = lambda x, y, z: np.einsum("gkc,gkc->gk", x, np.cross(y, z))  # noqa: E731
        vol = det(e1, e2, e3)
        lam = np.stack([det(q, e2, e3), det(e1, q, e3), det(e1, e2, q)], axis=-1) / vol[..., None]
        bary = np.concatenate([1 - lam.sum(-1, keepdims=True), lam], axis=-1)  # G x k x 4
        best = np.argmax(bary.min(-1), axis=1)
        rows = np.arange(len(gone))
        iu[gone] = (bary[rows, best] * u_coarse[cand_tets[cand[rows, best]]]).sum(-1)
    d = u_fine - iu
    return float(np.sqrt(max(d @ (fine_mass @ d), 0.0)))
