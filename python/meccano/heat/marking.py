"""Marking strategies (ALBERTA's names and defaults) on the squared element indicators.

- equidistribution (ES): refine T if eta_T^2 > theta_refine tol^2 / N; coarsen T if
  c_T^2 <= theta_coarsen tol^2 / N (N elements; the error spread evenly meets tol).
- maximum (MS): refine if eta_T > gamma_refine max eta; coarsen if c_T < gamma_coarsen max eta.
- Doerfler (GERS): refine a minimal set holding theta_doerfler^2 of sum eta_T^2; coarsen as ES.

What c_T is (``coarsen_by``):
- "element" (default, AMDiS's ESMarker and ALBERTA's marking): the element's own indicator,
  c_T = eta_T. The coarsening's injection error is estimated after the pass (the C2 term).
- "predicted": the element's indicator predicted on its coarse ancestor (h doubled: 16 times
  the residual part and 8 times the jump part in the L2 weights). With the same theta_coarsen it
  coarsens only where eta_T^2 is under about 1/16 of the element limit, so a mesh refined for a
  large u stays as u decays (the manufactured box run keeps its 28k tetrahedra from t = 0.15 to
  t = 1, where "element" goes back down to 1.5k).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STRATEGIES = ("equidistribution", "maximum", "doerfler")
COARSEN_BY = ("element", "predicted")


@dataclass(frozen=True)
class Marking:
    strategy: str = "equidistribution"
    theta_refine: float = 0.9
    theta_coarsen: float = 0.05
    gamma_refine: float = 0.5
    gamma_coarsen: float = 0.1
    theta_doerfler: float = 0.5
    coarsen_by: str = "element"

    def refine(self, eta2: np.ndarray, tol: float) -> np.ndarray:
        n = len(eta2)
        if self.strategy == "maximum":
            return eta2 > self.gamma_refine ** 2 * eta2.max()
        if self.strategy == "doerfler":
            order = np.argsort(-eta2)
            c = np.cumsum(eta2[order])
            m = int(np.searchsorted(c, self.theta_doerfler ** 2 * c[-1])) + 1
            out = np.zeros(n, dtype=bool)
            out[order[:m]] = True
            return out & (eta2 > 0)
        return eta2 > self.theta_refine * tol ** 2 / n

    def coarsen(self, coarsen2: np.ndarray, eta2: np.ndarray, tol: float) -> np.ndarray:
        """Coarsening marks from the squared element indicators ``eta2`` and their coarse-ancestor
        predictions ``coarsen2``."""
        n = len(eta2)
        c2 = eta2 if self.coarsen_by == "element" else coarsen2
        if self.strategy == "maximum":
            return c2 < self.gamma_coarsen ** 2 * eta2.max()
        return c2 <= self.theta_coarsen * tol ** 2 / n
