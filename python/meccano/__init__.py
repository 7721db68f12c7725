"""meccano: tetrahedral meshes and volume parameterizations of solids by the meccano method.

The public API works on numpy arrays; files go through :mod:`meccano.io` (meshio underneath).
"""
from ._core import MeccanoError
from .quality import quality_report, tet_quality
from .param import CubeMap, cube_map

__all__ = ["MeccanoError", "quality_report", "tet_quality"]
__all__ += ["CubeMap", "cube_map"]
__version__ = "0.1.0"
