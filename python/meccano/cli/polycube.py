"""``meccano polycube SURFACE -o P.json``: build a polycube meccano and the map of the surface onto
its boundary automatically, for a solid of any genus (docs/commands/polycube.md)."""
from __future__ import annotations

import sys
import time
from pathlib import Path


def add_parser(sub):
    p = sub.add_parser("polycube", help="build a polycube meccano and the surface's map onto it")
    p.add_argument("surface", help="closed surface (.obj, .stl, .ply, .off, .vtk, .vtu)")
    p.add_argument("-o", "--output", required=True, help="polycube file to write (JSON, docs/parts/polycube.md)")
    p.add_argument("--png", metavar="PICTURE", help="draw the map's charts here")
    p.add_argument("--choose", choices=("first", "least_distorted"), default="first",
                   help="curved solids: keep the first valid plain labelling (default), or build every "
                        "candidate (plain and depth-level labels, each smoothing and depth weight) and keep "
                        "the least distorted map (slower; docs/parts/polycube.md)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..polycube import PolycubeError, build_polycube, plot_charts, write_polycube
    from ..surface import read_surface_arrays

    v, f, _ = read_surface_arrays(args.surface)
    t = time.perf_counter()
    try:
        pc, rep = build_polycube(v, f, choose=args.choose)
    except PolycubeError as e:
        print(f"meccano polycube: error: {e}", file=sys.stderr)
        return 2
    seconds = time.perf_counter() - t
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    write_polycube(args.output, pc)
    p = rep["polycube"]
    print(f"{args.surface}: polycube of {p['cubes']} cubes, genus {p['genus']}, {p['charts']} charts, {p['corners']} "
          f"corners, {p['arcs']} arcs; map one-to-one: {rep['bijective']}, sigma1/sigma2 mean "
          f"{rep['mean_conformal_distortion']:.3f} max {rep['max_conformal_distortion']:.3g} ({seconds:.2f} s)")
    if "candidates" in rep:
        got = "plain labels" if rep["depth_weight"] is None else f"depth-level labels, depth weight {rep['depth_weight']:g}"
        print(f"chosen: {got}, beta {rep['beta']:g}, of {len(rep['candidates'])} valid candidate(s)")
    print(f"wrote {args.output}")
    if args.png:
        Path(args.png).parent.mkdir(parents=True, exist_ok=True)
        plot_charts(args.png, v, f, pc, rep, title=f"{Path(args.surface).name}: automatic polycube, {p['cubes']} cubes")
        print(f"wrote {args.png}")
    return 0
