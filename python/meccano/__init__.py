"""meccano: tetrahedral meshes and volume parameterizations of solids by the meccano method.

The public API works on numpy arrays; files go through :mod:`meccano.io` (meshio underneath).
"""
from ._core import MeccanoError
from .quality import quality_report, tet_quality
from .surface import (Surface, SurfaceError, SurfaceReadError, check_surface, read_surface,
                      write_surface)

__all__ = ["MeccanoError", "quality_report", "tet_quality"]
__all__ += ["Surface", "SurfaceError", "SurfaceReadError", "check_surface", "read_surface", "write_surface"]
__version__ = "0.1.0"
