"""meccano: tetrahedral meshes and volume parameterizations of solids by the meccano method.

The public API works on numpy arrays; files go through :mod:`meccano.io` (meshio underneath).
"""
from importlib.metadata import version as _version

__version__ = _version("meccano")  # pyproject takes it from the Cargo workspace

from ._core import ElementBudgetError, MeccanoError
from . import io
from .bisection import Polycube, RefinementForest
from .quality import quality_report, tet_quality
from .param import CubeMap, cube_map
from .smooth import smooth
from .mesh import MeshResult, mesh
from .adaptive import AdaptiveMesh, NotAMeccanoMeshError, UntanglingError, load
from .options import OptionError
from .batch import batch
from .surface import Surface, SurfaceError, SurfaceReadError, check_surface, read_surface, write_surface

__all__ = [
    "CubeMap", "ElementBudgetError", "MeccanoError", "Polycube", "RefinementForest", "Surface", "SurfaceError",
    "SurfaceReadError", "check_surface", "cube_map", "quality_report", "read_surface", "smooth",
    "tet_quality", "write_surface",
]
from .tspline import TSplineResult, tspline
__all__ += ["MeshResult", "mesh", "OptionError", "batch"]
__all__ += ["AdaptiveMesh", "NotAMeccanoMeshError", "UntanglingError", "load"]
__all__ += ["TSplineResult", "tspline"]
