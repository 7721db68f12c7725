"""``meccano check SURFACE``: is this surface usable by the meccano method, and if not, why not.

Exit status: 0 for a surface the mesher takes (after merging coincident vertices and, with
``--fill-holes``, after filling): closed, manifold, one piece, not self-intersecting; of genus 0
it is meshed on the cube, of genus > 0 on a polycube (built automatically, or ``--polycube``);
1 when the surface has defects, 2 when it cannot be read.
The input is never modified; ``-o`` is written atomically and only for a valid result.
"""
from __future__ import annotations

import json
import math
import sys

from .. import options
from ..surface import SURFACE_SUFFIXES, DEFAULT_MERGE_TOLERANCE, format_report, read_surface, write_surface


def add_parser(sub):
    p = sub.add_parser("check", help="check a surface (holes, non-manifold parts, genus, self-intersections)")
    p.add_argument("surface", help="surface file: .obj, .stl (ascii or binary), .ply, .off, .vtk, .vtu")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--fill-holes", action="store_true", help="close every hole with a refined, faired patch")
    p.add_argument("-o", "--output", help="write the cleaned (and filled) surface here if it is valid")
    p.add_argument("--merge-tolerance", type=float, default=DEFAULT_MERGE_TOLERANCE, metavar="R",
                   help="merge vertices closer than R times the bounding-box diagonal (default %(default)g)")
    p.add_argument("--no-self-intersections", action="store_true", help="skip the self-intersection test")
    p.set_defaults(run=run)


def _finite(x):
    """NaN/Inf (e.g. the positions of non-finite vertices) as null, so the output is strict JSON."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


def validate(args) -> None:
    options.input_file("SURFACE", args.surface, SURFACE_SUFFIXES)
    options.non_negative("--merge-tolerance", args.merge_tolerance)
    if args.output:
        options.output_file("-o", args.output, options.SURFACE_FORMATS, inputs=[args.surface])


def run(args) -> int:
    validate(args)
    surf = read_surface(args.surface, merge_tolerance=args.merge_tolerance, fill_holes=args.fill_holes,
                        self_intersections=not args.no_self_intersections, strict=False)
    written = None
    # Genus > 0: the solid is meshed on a polycube instead of the cube.
    meshable = None if not surf.valid else "cube" if surf.genus == 0 else "polycube"
    if args.output:
        if meshable:
            write_surface(args.output, surf)
            written = args.output
        else:
            print(f"meccano check: {args.output} not written: the surface has defects", file=sys.stderr)
    if args.json:
        print(json.dumps(_finite({"file": str(args.surface), "output": written, "meshable_with": meshable, **surf.report}),
                         allow_nan=False))
    else:
        print(format_report(surf.report, title=str(args.surface)))
        if surf.quads_split:
            print(f"  ({surf.quads_split} quads were split into triangles)")
        if meshable == "polycube":
            print(f"genus {surf.report['genus']}: the solid can be meshed with a polycube meccano of genus "
                  f"{surf.report['genus']}, built automatically (meccano mesh {args.surface} -o OUT) or given "
                  f"(--polycube P.json)")
        if written:
            print(f"wrote {written}")
    return 0 if meshable else 1
