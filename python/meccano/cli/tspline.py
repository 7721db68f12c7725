"""``meccano tspline MESH -o OUT.vtu``: the trivariate cubic T-spline of a meccano mesh.

Writes the Bezier elements as a VTU of VTK Bezier hexahedra (type 79), optionally the .npz
export, the JSON report and the pictures. Exit status 0 on success (1 if cells are still
negative after repair), 2 for a mesh it cannot use.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..io import atomic_output
from ..tspline import QUALITY_STEPS, QUALITY_TARGET, tspline, write_bezier_vtu, write_npz


def add_parser(sub):
    p = sub.add_parser("tspline", help="trivariate cubic T-spline of a meccano mesh (the paper's Section 5)")
    p.add_argument("mesh", help="a mesh written by meccano mesh (with its 'parametric' point data)")
    p.add_argument("-o", "--output", required=True, help="output VTU of Bezier hexahedra (VTK cell type 79)")
    p.add_argument("--npz", metavar="OUT.npz", help="also write the .npz export (Bezier elements, T-spline, extraction)")
    p.add_argument("--report", metavar="REPORT.json", help="write the JSON report here")
    p.add_argument("--png", metavar="PREFIX", help="write PREFIX_tmesh.png, PREFIX_surface.png, PREFIX_jacobian.png")
    p.add_argument("--no-repair", action="store_true", help="no refinement or optimisation of negative cells")
    p.add_argument("--max-rounds", type=int, default=None,
                   help="refinement rounds at most (default 0, or 1 with --no-quality)")
    p.add_argument("--repair-below", type=float, default=0.0, metavar="SJ",
                   help="also refine cells whose centre scaled Jacobian is below SJ (default 0: only non-positive)")
    p.add_argument("--fit", choices=("interpolate", "least-squares", "faired"), default="interpolate",
                   help="control points interpolating the volume map at the Greville points (default, the paper), "
                        "least squares over those points and the mesh nodes, or that least squares plus a thin-plate "
                        "fairing of the control net")
    p.add_argument("--fairing", type=float, default=0.0, metavar="LAMBDA",
                   help="--fit faired: the fairing energy's weight (default 0: the largest that keeps the node errors "
                        "within --fit-tolerance)")
    p.add_argument("--fit-tolerance", type=float, nargs=2, default=(0.01, 0.001), metavar=("MAX", "RMS"),
                   help="the quality optimisation's and --fit faired's bounds on the node error as fractions of the "
                        "solid's diagonal (default 0.01 0.001)")
    p.add_argument("--refine-fit", type=float, default=0.0, metavar="REL",
                   help="also refine cells around mesh nodes whose fit error exceeds REL times the solid's diagonal, "
                        "in the same rounds (default 0: off)")
    p.add_argument("--quality-target", type=float, default=QUALITY_TARGET, metavar="SJ",
                   help="the quality optimisation of the control points (on by default): lift every element's centre "
                        "scaled Jacobian towards SJ, in (0, 1), with the node errors within --fit-tolerance "
                        f"(default {QUALITY_TARGET:g})")
    p.add_argument("--quality-steps", type=int, default=QUALITY_STEPS, metavar="N",
                   help=f"the quality optimisation's Gauss-Newton steps at most (default {QUALITY_STEPS})")
    p.add_argument("--no-quality", action="store_true",
                   help="no quality optimisation: the interpolant and the paper's repair alone (faster; on the bunny "
                        "about 8.5 %% of the elements below 0.5 and the fit outside --fit-tolerance)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..tspline import TSplineInputError

    for name, v in (("--max-rounds", 0 if args.max_rounds is None else args.max_rounds), ("--repair-below", args.repair_below), ("--refine-fit", args.refine_fit),
                    ("--fairing", args.fairing), ("--quality-target", args.quality_target), ("--quality-steps", args.quality_steps)):
        if not 0 <= v < float("inf"):
            raise TSplineInputError(f"{name} must be >= 0 and finite, got {v}")
    for out in (args.output, args.npz, args.report, args.png):
        if out:
            Path(out).parent.mkdir(parents=True, exist_ok=True)
    res = tspline(args.mesh, repair=not args.no_repair, max_rounds=args.max_rounds, repair_below=args.repair_below,
                  fit=args.fit, refine_fit=args.refine_fit, fairing=args.fairing, fit_tolerance=tuple(args.fit_tolerance),
                  quality_target=0.0 if args.no_quality else args.quality_target, quality_steps=args.quality_steps)
    rep = res.report
    write_bezier_vtu(args.output, res)
    if args.npz:
        write_npz(args.npz, res)
    print(f"{args.output}: {rep['cells']} cells, {rep['bezier_elements']} Bezier elements, "
          f"{rep['control_points']} control points ({rep['anchors']} anchors), levels {rep['levels']}")
    print(f"scaled Jacobian: centre min {rep['min_scaled_jacobian_centre']:.4f} mean {rep['mean_scaled_jacobian_centre']:.4f}; "
          f"Gauss points min {rep['min_scaled_jacobian_gauss']:.4f} mean {rep['mean_scaled_jacobian_gauss']:.4f}; "
          f"{rep['pct_sj_below_0.5']:.2f}% of elements below 0.5 at the centre")
    print(f"negative elements: {rep['negative_cells_before_repair']} before repair, "
          f"{rep['negative_cells_after_refinement']} after refinement, {rep['negative_cells']} after optimisation")
    print(f"fit at the mesh nodes: max {rep['fit_max_abs']:.4g} ({100 * rep['fit_max_rel']:.3f}% of the diagonal), "
          f"RMS {rep['fit_rms_abs']:.4g} ({100 * rep['fit_rms_rel']:.4f}%)"
          + (f"; fairing weight {rep['fairing']:.3g}" if args.fit == "faired" else ""))
    print("stage times (s): " + ", ".join(f"{k} {x:.2f}" for k, x in rep["times"].items()))
    if args.report:
        atomic_output(args.report, lambda tmp: open(tmp, "w").write(json.dumps(rep, indent=1)))
    if args.png:
        from ..plots_tspline import tspline_pictures

        tspline_pictures(args.png, res, title=str(args.mesh))
    if rep["negative_cells"]:
        print(f"meccano tspline: warning: {rep['negative_cells']} Bezier elements still have a non-positive Jacobian",
              file=sys.stderr)
        return 1
    return 0
