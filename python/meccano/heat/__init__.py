"""Adaptive heat evolution on meccano meshes (the paper's Section 4).

u_t - div(k grad u) = f in the solid, u = g on its boundary, backward Euler with a variable
step, P1 elements on a mesh that refines and coarsens in place (:class:`meccano.AdaptiveMesh`),
driven by the Eriksson-Johnson residual estimator and Baensch's implicit strategy of type A.

One module a job: :mod:`.problems` (the moving source, the manufactured solution, the box
eigenfunction, the steady problems the space constant is derived from), :mod:`.solver` (one backward-Euler step: assembly, Dirichlet elimination, CG
with smoothed-aggregation AMG or Jacobi), :mod:`.estimator`, :mod:`.marking`, :mod:`.adapt`
(the time-space loop), :mod:`.output` (report.json, heat.pvd, the pictures).
"""
from .adapt import HeatOptions, HeatRun, run_heat
from .problems import BoxEigenfunction, Frame, HeatProblemError, Manufactured, MovingSource, SteadyPeak, SteadySines

__all__ = ["BoxEigenfunction", "Frame", "HeatOptions", "HeatProblemError", "HeatRun", "Manufactured", "MovingSource",
           "SteadyPeak", "SteadySines", "run_heat"]
