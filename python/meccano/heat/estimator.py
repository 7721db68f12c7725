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


def errors(points, tets, u, problem, t, qpoints):
    """(L2 error, H1-seminorm error) of the P1 field u against problem.exact at time t, by the
    degree-5 rule."""
    bary, w = fem.QUADRATURE_BARYCENTRIC, fem.QUADRATURE_WEIGHTS
    vol, grad = fem.gradients(points, tets, u)
    uq = u[tets] @ bary.T  # T by NQ
    ex = problem.exact(qpoints, t).reshape(len(tets), -1)
    l2 = np.sqrt((vol[:, None] * w[None, :] * (uq - ex) ** 2).sum())
    gex = problem.exact_gradient(qpoints, t).reshape(len(tets), -1, 3)
    dg = grad[:, None, :] - gex
    h1 = np.sqrt((vol[:, None] * w[None, :] * np.einsum("tqk,tqk->tq", dg, dg)).sum())
    return float(l2), float(h1)


def coarsening_error(fine_unit, fine_keys, fine_mass, u_fine, coarse_unit, coarse_keys, coarse_tets, u_coarse):
    """||U - I U||_L2 on the fine mesh: the error a coarsening's injection makes (Eriksson-Johnson's
    coarsening term, ALBERTA's C2 term). I U, the coarse P1 field, is evaluated at every fine node:
    a node the coarsening kept has its own value; a removed one lies in a coarse element of the
    nested meshes (located in the meccano's unit cube, where the forest's meshes are nested) and
    takes the coarse field's value there. Exact for the box; on a surface mesh the unit positions
    of boundary nodes slid by a repair make the nesting (and this value) approximate."""
    from scipy.spatial import cKDTree

    fk = np.ascontiguousarray(fine_keys, dtype=np.int64)
    ck = np.ascontiguousarray(coarse_keys, dtype=np.int64)
    view = lambda a: a.view([("", a.dtype)] * a.shape[1]).ravel()  # noqa: E731 (rows as records)
    order = np.argsort(view(ck), kind="stable")
    pos = np.searchsorted(view(ck)[order], view(fk))
    pos = np.minimum(pos, len(ck) - 1)
    kept = view(ck)[order][pos] == view(fk)
    iu = np.empty(len(fk))
    iu[kept] = u_coarse[order[pos[kept]]]
    gone = np.flatnonzero(~kept)
    if len(gone):
        corners = coarse_unit[coarse_tets]  # T x 4 x 3
        tree = cKDTree(corners.mean(axis=1))
        k = min(16, len(coarse_tets))
        _, cand = tree.query(fine_unit[gone], k=k)
        cand = cand.reshape(len(gone), k)
        # Barycentric coordinates of each removed node in each candidate element.
        a = corners[cand]  # G x k x 4 x 3
        m = np.transpose(a[:, :, 1:] - a[:, :, :1], (0, 1, 3, 2))  # G x k x 3 x 3
        rhs = fine_unit[gone][:, None, :] - a[:, :, 0]
        lam = np.linalg.solve(m, rhs[..., None])[..., 0]
        bary = np.concatenate([1 - lam.sum(-1, keepdims=True), lam], axis=-1)  # G x k x 4
        best = np.argmax(bary.min(-1), axis=1)
        b = bary[np.arange(len(gone)), best]
        t = coarse_tets[cand[np.arange(len(gone)), best]]
        iu[gone] = (b * u_coarse[t]).sum(-1)
    d = u_fine - iu
    return float(np.sqrt(max(d @ (fine_mass @ d), 0.0)))
