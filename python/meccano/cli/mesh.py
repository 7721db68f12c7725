"""``meccano mesh SURFACE -o OUT``: tetrahedral mesh and volume parameterization of a solid.

Writes the mesh by file ending (.vtu, .msh, .mesh) with the parametric coordinates as point
data and q1, q2, q3 as cell data; optionally the JSON report and the pictures. Exit status 0 on
success, 2 for a surface ``meccano check`` rejects or bad options.
"""
from __future__ import annotations

import json
from pathlib import Path
import sys

import numpy as np

from .. import options
from ..io import atomic_output, write_tet_mesh
from ..mesh import DEFAULT_EPS_REL, mesh
from ..polycube import PolycubeError
from ..report import format_quality_table
from ..options import MAX_LEVEL, MESH_OUTPUT_FORMATS, mesh_options
from ..surface import SURFACE_SUFFIXES, OpenSurfaceError, SurfaceError, format_report, read_surface_arrays


def add_parser(sub):
    p = sub.add_parser("mesh", help="mesh the solid bounded by a surface (the meccano method)")
    p.add_argument("surface", help="closed surface: .obj, .stl, .ply, .off, .vtk, .vtu (genus > 0: a polycube meccano)")
    p.add_argument("-o", "--output", required=True, help=f"output mesh ({', '.join(MESH_OUTPUT_FORMATS)})")
    p.add_argument("--report", metavar="REPORT.json", help="write the JSON report here")
    p.add_argument("--png", metavar="PREFIX", help="write PREFIX_section.png, PREFIX_quality.png, PREFIX_boundary.png")
    add_mesh_options(p)
    p.add_argument("--polycube", metavar="P.json",
                   help="polycube meccano (unit cubes by integer coordinates, optional map of the surface's vertices "
                        "onto its boundary; see docs/parts/polycube.md) instead of the cube: solids of any genus")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def add_mesh_options(p):
    """The meshing options ``meccano mesh`` and ``meccano batch`` share."""
    tol = p.add_mutually_exclusive_group()
    tol.add_argument("--max-error", type=float, metavar="X",
                     help="guaranteed bound on the distance between the mesh boundary and the surface (two-sided "
                          "Hausdorff), in the model's units")
    tol.add_argument("--max-error-rel", type=float, metavar="R",
                     help="the same relative to the bounding-box diagonal (0.005: within 0.5%% of the diagonal)")
    tol.add_argument("--eps", type=float, help="absolute tolerance on the paper's d(T) (a volume)")
    tol.add_argument("--eps-rel", type=float,
                     help=f"the paper's d(T) relative to the bounding-box diagonal cubed (default {DEFAULT_EPS_REL:g})")
    p.add_argument("--fill-holes", action="store_true", help="close the surface's holes first")
    p.add_argument("--min-level", type=int, default=9,
                   help=f"uniform bisections before adapting, 0 to {MAX_LEVEL} (default 9)")
    p.add_argument("--polish-sweeps", type=int, default=0, metavar="N",
                   help="after untangling, up to N more SUS sweeps with the boundary sliding on the surface within "
                        "its distance bound: better quality, more time (default 0: none)")
    p.add_argument("--max-elements", type=int, default=None, metavar="N",
                   help="stop with ElementBudgetError once the refinement has built more than N elements before "
                        "meeting the tolerance (default: no limit)")


def mesh_kwargs(args) -> dict:
    """The keyword arguments of :func:`meccano.mesh` from parsed options, checked."""
    kw = dict(eps=args.eps, eps_rel=args.eps_rel, max_error=args.max_error, max_error_rel=args.max_error_rel,
              fill_holes=args.fill_holes, min_level=args.min_level, polish_sweeps=args.polish_sweeps,
              max_elements=args.max_elements)
    mesh_options(**{k: v for k, v in kw.items() if k != "fill_holes"})
    return kw


PNG_SUFFIXES = ("_section.png", "_quality.png", "_boundary.png")


def validate(args) -> None:
    """Every option, before the surface is read."""
    options.input_file("SURFACE", args.surface, SURFACE_SUFFIXES)
    mesh_kwargs(args)
    options.output_file("-o", args.output, MESH_OUTPUT_FORMATS, inputs=[args.surface])
    if args.report:
        options.output_file("--report", args.report, [".json"], inputs=[args.surface])
    if args.png:
        options.output_prefix("--png", args.png, PNG_SUFFIXES, inputs=[args.surface])
    if args.polycube:
        options.input_file("--polycube", args.polycube, [".json"])


def run(args) -> int:
    validate(args)
    v, f, _ = read_surface_arrays(args.surface)
    pc = None
    if args.polycube:
        from ..polycube import read_polycube

        try:
            pc = read_polycube(args.polycube)
            pc.summary()
        except PolycubeError as e:
            print(f"meccano mesh: error: {e}", file=sys.stderr)
            return 2
    try:
        res = mesh(v, f, **mesh_kwargs(args), progress=not args.quiet, polycube=pc)
    except SurfaceError as e:
        print(format_report(e.report, title=str(args.surface)), file=sys.stderr)
        # The report above lists the defects; the error line names the class, not the list again.
        hint = "; --fill-holes closes the holes" if isinstance(e, OpenSurfaceError) else ""
        print(f"meccano mesh: error: {args.surface} is not a valid surface for the meccano method "
              f"({type(e).__name__}: the defects are listed above{hint})", file=sys.stderr)
        return 2
    except PolycubeError as e:
        print(f"meccano mesh: error: {e}", file=sys.stderr)
        return 2
    q = res.quality
    write_tet_mesh(args.output, res.points, res.tets, point_data={"parametric": res.parametric},
                   cell_data={"q1": q[:, 0], "q2": q[:, 1], "q3": q[:, 2]})
    rep = res.report
    print(format_quality_table(rep, title=f"{args.output}"))
    t = rep["times"]
    print("stage times (s): " + ", ".join(f"{k} {x:.2f}" for k, x in t.items()))
    if "polycube" in rep:
        pcs = rep["polycube"]
        print(f"polycube: {pcs['cubes']} cubes, genus {pcs['genus']}, {pcs['charts']} charts, {pcs['corners']} corners, "
              f"{pcs['arcs']} arcs; map distortion mean {pcs['mean_conformal_distortion']:.3f}, "
              f"max {pcs['max_conformal_distortion']:.3g}")
    print(f"surface error: {rep['hausdorff_abs']:.4g} ({100 * rep['hausdorff_rel']:.3f}% of the diagonal, sampled both ways), "
          f"bound {rep['hausdorff_bound_abs']:.4g} ({100 * rep['hausdorff_bound_rel']:.3f}%); "
          f"peak memory {rep['peak_memory_bytes'] / 2**20:.0f} MiB")
    if args.report:
        atomic_output(args.report, lambda tmp: Path(tmp).write_text(json.dumps(rep, indent=1)))
    if args.png:
        from ..plots import boundary_view, cross_section, quality_curves

        faces = _boundary_faces(res.tets)
        cross_section(f"{args.png}_section.png", res.points, res.tets, q1=q[:, 0], title=f"{args.surface}: cross-section")
        quality_curves(f"{args.png}_quality.png", {"meccano": q}, title=str(args.surface))
        boundary_view(f"{args.png}_boundary.png", res.points, faces, title=f"{args.surface}: mesh boundary")
    return 0


def _boundary_faces(tets):
    """Faces in exactly one tetrahedron, outward (right-hand normals)."""
    t = np.asarray(tets)
    f = np.vstack([t[:, [1, 2, 3]], t[:, [0, 3, 2]], t[:, [0, 1, 3]], t[:, [0, 2, 1]]])
    key = np.sort(f, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return f[cnt[inv.ravel()] == 1]
