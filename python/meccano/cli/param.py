"""``meccano param SURFACE``: map a closed genus-0 surface one-to-one onto a cube's boundary, or
(``--polycube P.json`` with a map) validate the map of a surface of any genus onto a polycube's
boundary and draw its charts."""
from __future__ import annotations

import json
import time
from pathlib import Path

from .. import options
from ..surface import SURFACE_SUFFIXES, read_surface


def add_parser(sub):
    p = sub.add_parser("param", help="map a genus-0 surface one-to-one onto the cube boundary (Pi)")
    p.add_argument("surface", help="closed genus-0 triangle surface (.obj, .stl, .ply, .off, .vtk, .vtu)")
    p.add_argument("--fill-holes", action="store_true", help="close the surface's holes first (an explicit repair)")
    p.add_argument("--png", help="write the six faces unfolded with the image triangulation")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--center", type=float, nargs=3, metavar=("X", "Y", "Z"), help="cube centre (default: volume centroid)")
    p.add_argument("--edge", type=float, help="cube edge length (default: cube root of the volume)")
    p.add_argument("--polycube", metavar="P.json",
                   help="validate the polycube file's map of this surface onto the polycube's boundary (any genus) "
                        "and, with --png, draw its charts (docs/parts/polycube.md)")
    p.set_defaults(run=run)


def run_polycube(args) -> int:
    import sys

    import numpy as np

    from ..polycube import PolycubeError, plot_charts, polycube_map_report, read_polycube
    from ..surface import read_surface_arrays

    v, f, _ = read_surface_arrays(args.surface)
    try:
        pc = read_polycube(args.polycube)
        t = time.perf_counter()
        rep = polycube_map_report(v, f, pc)
    except PolycubeError as e:
        print(f"meccano param: error: {e}", file=sys.stderr)
        return 2
    seconds = time.perf_counter() - t
    if args.png:
        plot_charts(args.png, v, f, pc, rep, title=f"{Path(args.surface).name}: {len(f)} triangles on "
                    f"{rep['polycube']['cubes']} cubes, bijective={rep['bijective']}")
    if args.json:
        out = {k: x for k, x in rep.items() if k != "chart"}
        print(json.dumps(out, default=lambda o: o.tolist() if isinstance(o, np.ndarray) else str(o)))
    else:
        p = rep["polycube"]
        print(f"{args.surface}: {len(v)} vertices, {len(f)} triangles on a polycube of {p['cubes']} cubes (genus "
              f"{p['genus']}, {p['charts']} charts, {p['corners']} corners, {p['arcs']} arcs); bijective: "
              f"{rep['bijective']} ({seconds:.2f} s); sigma1/sigma2 mean {rep['mean_conformal_distortion']:.3f}, "
              f"max {rep['max_conformal_distortion']:.3g}")
    return 0


def validate(args) -> None:
    options.input_file("SURFACE", args.surface, SURFACE_SUFFIXES)
    options.finite_point("--center", args.center)
    options.positive("--edge", args.edge)
    if args.png:
        options.output_file("--png", args.png, [".png"], inputs=[args.surface])
    if args.polycube:
        options.input_file("--polycube", args.polycube, [".json"])


def run(args) -> int:
    validate(args)
    if args.polycube:
        return run_polycube(args)
    from ..param import cube_map, format_distortion_table, plot_unfolded

    surf = read_surface(args.surface, fill_holes=args.fill_holes)
    surf.require_genus_0("the cube map (without --polycube)")
    v, f = surf.vertices, surf.faces
    t = time.perf_counter()
    cmap = cube_map(v, f, center=args.center, edge=args.edge)
    seconds = time.perf_counter() - t
    rep = cmap.report()
    rep["seconds"] = seconds
    if args.png:
        plot_unfolded(cmap, args.png, title=f"{Path(args.surface).name}: {len(f)} triangles, bijective={rep['bijective']}")
    if args.json:
        print(json.dumps(rep))
    else:
        s = rep["stats"]
        print(f"{args.surface}: {rep['vertices']} vertices, {rep['triangles']} triangles after {s['splits']} edge splits; "
              f"bijective: {rep['bijective']} ({seconds:.2f} s)")
        print(format_distortion_table(rep["distortion"]))
    return 0
