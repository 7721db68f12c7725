"""The meccano mesher end to end: a closed genus-0 surface in, a valid tetrahedral mesh of the
solid and its volume parameterization (each node's position in the meccano cube) out.

Pipeline (paper, Section 2; Rust core ``meccano_core::mesher``): surface intake (the same
checks as ``meccano check``, before any work) -> cube meccano -> 6 Kuhn tetrahedra -> Kossaczky
refinement until every boundary face is within the tolerance of the surface -> chord layer -> boundary nodes mapped by Pi ->
harmonic relocation of inner nodes -> SUS with boundary nodes sliding on the surface.

Pi is the cube parameterization (``meccano param``): six patches mapped onto the
cube's faces, validated one-to-one; the cube is centred at the volume centroid with the solid's
volume. Of the cube's orientations, the one whose map is least distorted is used (the patch
layout decides the mesh's quality); if its mesh cannot be untangled, the next one is tried.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from . import _core
from .options import mesh_options
from .quality import quality_report, tet_quality
from .polycube import PolycubeMapError, build_polycube, named
from .surface import DEFAULT_MERGE_TOLERANCE, check_surface

#: Default tolerance: the paper's d(T) <= DEFAULT_EPS_REL * (bounding-box diagonal)^3. A
#: guaranteed distance is max_error_rel (0.5 %: ``max_error_rel=5e-3``); not the default yet, as
#: it costs quality on some solids (docs/parts/mesher.md). The value is the core's
#: (``meccano_core::mesher::pipeline::DEFAULT_EPS_REL``), so the CLI's help names what is used.
DEFAULT_EPS_REL = _core.DEFAULT_EPS_REL
STAGES = ("param", "refine", "chords", "map", "relocate", "sus", "report")


@dataclass
class MeshResult:
    """points #P by 3; tets #T by 4 (int64, positively oriented); parametric #P by 3 (each
    node's position in the meccano cube, in the solid's units); boundary #P bool;
    quality #T by 3 (q1, q2, q3); report: the JSON report; stats: pipeline details;
    adaptive: the same mesh as a :class:`meccano.AdaptiveMesh` (forest, meccano positions and
    Pi kept), which refines and coarsens in place; it does not change the arrays above. None
    for a polycube meccano (genus > 0), whose map cannot be saved for adapting yet."""

    points: np.ndarray
    tets: np.ndarray
    parametric: np.ndarray
    boundary: np.ndarray
    quality: np.ndarray
    report: dict
    stats: dict = field(default_factory=dict)
    adaptive: "AdaptiveMesh | None" = None


def _progress_bar(enabled: bool):
    if not enabled:
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=len(STAGES), desc="meccano mesh", unit="stage", leave=False)
    done = set()

    def update(stage, k, n):
        if stage == "refine":
            bar.set_postfix_str(f"refine round {k}: {n} tets")
            return
        if stage not in done:
            if stage != "param" and "refine" not in done:
                done.add("refine")
                bar.update(1)  # refinement finished when the first later stage reports
            done.add(stage)
            bar.update(1)
            bar.set_postfix_str(stage)

    return bar, update


def mesh(vertices, faces, eps: float | None = None, eps_rel: float | None = None, *, max_error: float | None = None,
         max_error_rel: float | None = None, fill_holes: bool = False,
         merge_tolerance: float = DEFAULT_MERGE_TOLERANCE, min_level: int = 9, max_level: int = 30,
         max_sweeps: int = 300, polish_sweeps: int = 0, max_elements: int | None = None, progress: bool = False,
         polycube=None) -> MeshResult:
    """Mesh the solid bounded by a surface.

    vertices: #V by 3 float; faces: #F by 3 int (0-based). The inputs are not modified.
    max_error: the largest distance allowed between the mesh boundary and the surface, both ways
    (a guaranteed bound on the two-sided Hausdorff distance, in the model's units); max_error_rel:
    the same relative to the bounding-box diagonal. eps, eps_rel instead: the paper's d(T) (a
    volume, or relative to the cube of the diagonal), which bounds no distance. At most one of
    the four; none gives eps_rel = DEFAULT_EPS_REL. ``report["hausdorff_bound_rel"]``
    is the bound measured on the mesh built, ``report["hausdorff_rel"]`` the distance sampled.
    fill_holes: close holes first (as ``meccano check --fill-holes``).
    min_level: uniform bisections before adapting (3 per halving; 9 = 8 cubes per side).
    max_level: no element is bisected more often than this.
    polish_sweeps: after SUS has made the mesh valid, up to this many more SUS sweeps to a tighter
    settling test, boundary nodes sliding on the surface within the distance bound the mesh has
    then (0: none). Raises the quality at a cost in time (docs/parts/mesher.md).
    max_elements: the refinement stops with :class:`meccano.ElementBudgetError` once it has built
    more elements than this before meeting the tolerance (None: no limit), a bound on the time
    and memory a tolerance too fine for the surface would take.
    polycube: a :class:`meccano.polycube.Polycube` (cubes, placement, and the map of the
    surface's vertices, in the input's vertex order, onto its boundary): the meccano for a
    solid of genus > 0 (or any genus), instead of the cube. The report then holds ``polycube``
    (cubes, charts, corners, the map's distortion); parametric coordinates are polycube points
    placed in the solid (``origin + edge * q``; in the solid turned
    by the polycube's ``rotation`` when it has one, where the polycube is axis-aligned).
    Without a polycube, a surface of genus > 0 gets one automatically
    (:func:`meccano.polycube.build_polycube`; where it cannot build one,
    :class:`meccano.polycube.PolycubeBuildError` says why).
    Raises :class:`meccano.OptionError` for a bad option and the :class:`meccano.SurfaceError`
    subclass of ``meccano check`` for a bad surface (both before any meshing), the named
    :class:`meccano.polycube.PolycubeError` subclasses for a bad polycube or map,
    :class:`meccano.UntanglingError` for a mesh left inverted, :class:`meccano.ElementBudgetError`
    for a refinement past ``max_elements``, :class:`meccano.MeccanoError` for another failed stage.
    """
    mesh_options(eps=eps, eps_rel=eps_rel, max_error=max_error, max_error_rel=max_error_rel, min_level=min_level,
                 max_level=max_level, max_sweeps=max_sweeps, polish_sweeps=polish_sweeps, max_elements=max_elements)
    t0 = time.perf_counter()
    surf = check_surface(vertices, faces, merge_tolerance=merge_tolerance, fill_holes=fill_holes)
    vertex_map = None
    automatic = False
    t_polycube = 0.0
    if polycube is None and surf.genus > 0:
        # Genus > 0 and no polycube: build one, or say why not.
        t1 = time.perf_counter()
        polycube, _ = build_polycube(surf.vertices, surf.faces)
        vertex_map, automatic = polycube.vertex_map, True
        t_polycube = time.perf_counter() - t1
    if polycube is not None and not automatic:
        polycube.summary()  # named errors for bad cubes before any other work
        if polycube.vertex_map is not None:
            m = np.asarray(polycube.vertex_map, dtype=np.float64)
            n_in = len(np.asarray(vertices))
            if m.shape != (n_in, 3):
                raise PolycubeMapError(f"the map has {m.shape[0]} points but the surface has {n_in} vertices", "map_not_one_to_one")
            if (surf.input_vertex < 0).any():
                raise PolycubeMapError("hole filling made vertices the map does not cover", "map_not_one_to_one")
            vertex_map = m[surf.input_vertex]
    t_intake = time.perf_counter() - t0 - t_polycube
    bar, update = _progress_bar(progress)
    try:
        tol = [None if x is None else float(x) for x in (eps, eps_rel, max_error, max_error_rel)]
        budget = None if max_elements is None else int(max_elements)
        if polycube is None:
            out = _core.mesh_surface(surf.vertices, surf.faces, *tol, int(min_level), int(max_level),
                                     int(max_sweeps), int(polish_sweeps), budget, update)
        else:
            # an automatic polycube's map is of the solid turned to the axes: the core meshes it turned
            turn = None if polycube.rotation is None else np.asarray(polycube.rotation, dtype=np.float64).tolist()
            try:
                out = _core.mesh_polycube(surf.vertices, surf.faces, np.asarray(polycube.cubes, dtype=np.int64), vertex_map,
                                          None if polycube.origin is None else [float(x) for x in polycube.origin],
                                          polycube.edge, turn, *tol, int(min_level), int(max_level),
                                          int(max_sweeps), int(polish_sweeps), budget, update)
            except _core.PolycubeError as e:
                raise named(e) from None
    finally:
        if bar is not None:
            bar.close()
    points, tets = out["points"], out["tets"]
    q, inverted = tet_quality(points, tets)
    report = quality_report(points, tets, auto_orient=False)
    report.pop("orientation_flipped", None)
    # the automatic polycube's build is its own stage: the Rust map stage only validates its map
    times = {"intake": t_intake, **({"polycube": t_polycube} if automatic else {}), **out["times"]}
    times["total"] = time.perf_counter() - t0
    h_abs = max(out["hausdorff_out_to_in"], out["hausdorff_in_to_out"])
    report["times"] = times
    report["peak_memory_bytes"] = peak_rss_bytes()
    report["hausdorff_abs"] = h_abs
    report["hausdorff_rel"] = h_abs / out["diagonal"]
    report["hausdorff_bound_abs"] = out["hausdorff_bound"]
    report["hausdorff_bound_rel"] = out["hausdorff_bound"] / out["diagonal"]
    stats = {k: out[k] for k in ("eps", "forest_leaves", "chord_splits", "untangle_retries", "refine_rounds", "faces_tested",
                                 "max_distance", "faces_at_level_cap", "inverted_after_mapping", "sus_sweeps",
                                 "sus_stop", "hausdorff_out_to_in", "hausdorff_in_to_out", "diagonal",
                                 "cube_origin", "cube_edge", "orientation_rank", "mean_conformal_distortion",
                                 "hausdorff_bound")}
    stats["leaf_of_tet"] = out["leaf_of_tet"]
    if "polycube" in out:
        report["polycube"] = dict(out["polycube"])
        report["polycube"]["origin"] = list(out["cube_origin"])
        report["polycube"]["edge"] = out["cube_edge"]
        report["polycube"]["automatic"] = automatic
    from .adaptive import AdaptiveMesh

    return MeshResult(points, tets, out["parametric"], out["boundary"], q, report, stats, AdaptiveMesh(out["adaptive"]) if out["adaptive"] is not None else None)


def peak_rss_bytes() -> int:
    """This process's peak resident memory. Linux's ru_maxrss survives fork and exec, so a mesher
    started by a large process would report its parent's peak; VmHWM belongs to this program."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        import resource
    except ImportError:  # Windows: no portable peak figure without extra packages
        return 0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak if sys.platform == "darwin" else peak * 1024  # bytes on macOS, KiB elsewhere
