"""meccano: tetrahedral meshes and volume parameterizations of solids by the meccano method.

The public API works on numpy arrays; files go through :mod:`meccano.io` (meshio underneath).
"""
from ._core import MeccanoError
from . import io
from .bisection import Polycube, RefinementForest
from .quality import quality_report, tet_quality
from .smooth import smooth

__all__ = ["MeccanoError", "Polycube", "RefinementForest", "quality_report", "smooth", "tet_quality"]
__version__ = "0.1.0"
