"""meccano: tetrahedral meshes and volume parameterizations of solids by the meccano method.

The public API works on numpy arrays; files go through :mod:`meccano.io` (meshio underneath).
"""
from ._core import MeccanoError
from . import io
from .quality import quality_report, tet_quality
from .bisection import Polycube, RefinementForest

__all__ = ["MeccanoError", "quality_report", "tet_quality"]
__all__ += ["Polycube", "RefinementForest"]
__version__ = "0.1.0"
