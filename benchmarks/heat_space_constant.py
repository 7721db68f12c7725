"""The space estimator's own effectivity on steady problems (docs/parts/heat.md, where
KUHN_SPACE_CONSTANT comes from): -Laplace u = f on [-1, 1]^3, Kuhn meshes of n cubes a side,
backward Euler with long steps from 0 until U is the FE solution (eta_time = 0), then
eta_space (C0 = C1 = 1) over the L2 error.

Problems: the steady sines (the constant is derived from them alone), the skewed steady peak,
and the benchmark's Gaussian frozen at its peak (a check, never used to set the constant).

Usage: python benchmarks/heat_space_constant.py [N ...]   (default 4 6 8 12 16 24)
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def frozen_gaussian():
    from meccano.heat import Manufactured

    class FrozenGaussian(Manufactured):
        """u = exp(-10 |x|^2) (the manufactured u at t = 0.5), -Laplace u = f, g = u."""

        name = "frozen-gaussian"

        def exact(self, x, t):
            return super().exact(x, 0.5)

        def exact_gradient(self, x, t):
            return super().exact_gradient(x, 0.5)

        def source(self, x, t):
            r2 = (x ** 2).sum(axis=1)
            return -(4.0 * self.a ** 2 * r2 - 6.0 * self.a) * self.exact(x, t)

        def initial(self, x):
            return np.zeros(len(x))

    return FrozenGaussian()


def main(argv=None):
    from bench_heat import FixedMesh
    from meccano.heat import Frame, HeatOptions, SteadyPeak, SteadySines, run_heat
    from meccano.heat.estimator import KUHN_SPACE_CONSTANT

    ns = [int(a) for a in (argv if argv is not None else sys.argv[1:])] or [4, 6, 8, 12, 16, 24]
    for prob in (SteadySines(), SteadyPeak(), frozen_gaussian()):
        for n in ns:
            m = FixedMesh([-1.0] * 3, [1.0] * 3, n)
            o = HeatOptions(t_end=40.0, tau0=2.0, tau_min=1.0, tau_max=2.0, adapt=False, tol=1e9)
            s = run_heat(m, prob, Frame(np.zeros(3), 1.0), o).steps[-1]
            r = s["eta_space"] / s["error_l2"]
            print(f"{prob.name:15s} n={n:2d}: eta_space / error {r:.3f} (x KUHN_SPACE_CONSTANT: {r * KUHN_SPACE_CONSTANT:.3f}; "
                  f"eta_time / eta_space {s['eta_time'] / s['eta_space']:.1e}, error {s['error_l2']:.3e})", flush=True)


if __name__ == "__main__":
    sys.exit(main())
