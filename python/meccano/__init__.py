"""meccano: tetrahedral meshes and volume parameterizations of solids by the meccano method.

The public API works on numpy arrays; files go through :mod:`meccano.io` (meshio underneath).
"""
from ._core import MeccanoError
from . import io
from .bisection import Polycube, RefinementForest
from .quality import quality_report, tet_quality
from .smooth import smooth
from .surface import Surface, SurfaceError, SurfaceReadError, check_surface, read_surface, write_surface

__all__ = [
    "MeccanoError", "Polycube", "RefinementForest", "Surface", "SurfaceError", "SurfaceReadError",
    "check_surface", "quality_report", "read_surface", "smooth", "tet_quality", "write_surface",
]
__version__ = "0.1.0"
