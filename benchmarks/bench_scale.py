"""How meccano grows with the input and with the mesh: the cube map over a size sweep of one
surface, and one very large mesh.

1. The sweep: two surfaces, each subdivided (midpoint, 1 -> 4 triangles, which keeps the surface
   exactly and so keeps it valid): spot (5.9k triangles) at 23k, 94k, 375k, 1.5M and nefertiti
   (102k) at 102k, 410k, 1.6M. Each is mapped onto the cube (``meccano.param.cube_map``) in a
   fresh process, best of ``--runs``: time and that process's peak resident memory (VmHWM,
   the surface read included).
2. The large mesh: ``meccano mesh nefertiti --min-level L`` (uniform Kossaczky level L in the
   cube, 6 * 2^L tetrahedra before the boundary refinement; L = 19 gives about 5 million), its
   time per stage, tetrahedra per second, peak memory per tetrahedron and validity.

Last lines: ``param_s_<surface>_<triangles>=`` and ``param_peak_mib_<surface>_<triangles>=`` per
size, ``param_time_exponent_<surface>=`` and ``param_memory_exponent_<surface>=`` (slopes of log
time and log memory over log triangles, 1 = linear),
then ``large_tets=``, ``large_s=``, ``large_tets_per_s=``, ``large_bytes_per_tet=``,
``large_inverted=``, ``large_min_q1=``.
Targets (printed, not asserted; issue 13): param growing linearly, <= 600 bytes per tetrahedron
at the 5M size.

Usage: python benchmarks/bench_scale.py [--runs 1] [--level 19] [--no-large] [--work DIR]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / "data" / "surfaces"
SWEEP = {"spot": (1, 2, 3, 4), "nefertiti": (0, 1, 2)}  # surface: numbers of subdivisions

_MAP_ONE = r"""
import json, sys, time
import numpy as np
from meccano.mesh import peak_rss_bytes
from meccano.param import cube_map
d = np.load(sys.argv[1])
v, f = d["v"], d["f"]
t = time.perf_counter()
cm = cube_map(v, f)
s = time.perf_counter() - t
print(json.dumps({"seconds": s, "peak": peak_rss_bytes(), "bijective": bool(cm.is_bijective()),
                  "stats": {k: v for k, v in cm.stats().items() if isinstance(v, (int, float))}}))
"""


def subdivide(v, f):
    """Midpoint subdivision: every triangle into four; the surface itself is unchanged."""
    e = np.sort(np.vstack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    edges, inv = np.unique(e, axis=0, return_inverse=True)
    mid = len(v) + inv.reshape(3, -1).T  # per face: midpoints of edges 01, 12, 20
    v2 = np.vstack([v, 0.5 * (v[edges[:, 0]] + v[edges[:, 1]])])
    a, b, c = f.T
    m01, m12, m20 = mid.T
    f2 = np.vstack([np.c_[a, m01, m20], np.c_[m01, b, m12], np.c_[m20, m12, c], np.c_[m01, m12, m20]])
    return v2, f2


def sweep_surfaces(work: Path):
    """The sweep's surfaces as .npz files, made once per work folder: {(surface, triangles): path}."""
    from meccano.surface import read_surface

    out = {}
    for name, levels in SWEEP.items():
        src = read_surface(DATA / f"{name}.obj")
        v, f, done = src.vertices, src.faces, 0
        for level in levels:
            while done < level:
                v, f = subdivide(v, f)
                done += 1
            path = work / f"{name}-{len(f)}.npz"
            if not path.is_file():
                np.savez(path, v=v, f=f)
            out[(name, len(f))] = path
    return out


def size_name(n: int) -> str:
    return f"{n / 1e6:.1f}M" if n >= 1e6 else f"{n / 1e3:.0f}k"


def time_map(path: Path, runs: int):
    best = None
    for _ in range(runs):
        r = subprocess.run([sys.executable, "-c", _MAP_ONE, str(path)], capture_output=True, text=True)
        if r.returncode != 0:
            raise SystemExit(f"cube_map failed on {path.name}: {r.stderr.strip().splitlines()[-1:]}")
        rec = json.loads(r.stdout.strip().splitlines()[-1])
        if best is None or rec["seconds"] < best["seconds"]:
            best = rec
    return best


def slope(x, y):
    lx, ly = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    return float(np.polyfit(lx, ly, 1)[0])


def large_mesh(level: int, work: Path):
    rep = work / "large.json"
    cmd = [sys.executable, "-m", "meccano", "mesh", str(DATA / "nefertiti.obj"), "-o", str(work / "large.vtu"),
           "--min-level", str(level), "--report", str(rep), "--quiet"]
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if r.returncode != 0:
        return None, wall, r.stderr.strip().splitlines()[-1:]
    return json.loads(rep.read_text()), wall, None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--level", type=int, default=19)
    ap.add_argument("--no-large", action="store_true")
    ap.add_argument("--work", help="folder for the sweep's surfaces and the large mesh (default: temporary)")
    a = ap.parse_args(argv)
    tmp = None
    if a.work:
        work = Path(a.work)
        work.mkdir(parents=True, exist_ok=True)
    else:
        tmp = tempfile.TemporaryDirectory()
        work = Path(tmp.name)
    print(f"cores {os.cpu_count()}, load average {os.getloadavg()[0]:.1f}, "
          f"RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', 'all')}")
    surfaces = sweep_surfaces(work)
    rows = []
    for (name, n), path in surfaces.items():
        rec = time_map(path, a.runs)
        st = rec["stats"]
        rows.append((name, n, rec))
        print(f"  {name:>9} {size_name(n):>5}: {n:8d} triangles  map {rec['seconds']:7.3f} s  peak "
              f"{rec['peak'] / 2**20:6.0f} MiB  bijective={rec['bijective']}  (sphere {st.get('seconds_sphere', 0):.2f}, "
              f"patches {st.get('seconds_patches', 0):.2f}, solve {st.get('seconds_solve', 0):.2f}, "
              f"index {st.get('seconds_index', 0):.2f} s)", flush=True)
    large = None
    if not a.no_large:
        large, wall, err = large_mesh(a.level, work)
        if large is None:
            print(f"  large mesh (--min-level {a.level}) failed after {wall:.0f} s: {err}")
        else:
            t = large["times"]
            print(f"  large mesh: nefertiti --min-level {a.level}: {large['tets']} tets in {t['total']:.1f} s "
                  f"(wall {wall:.1f} s; " + ", ".join(f"{k} {v:.1f}" for k, v in t.items() if k != "total")
                  + f"), peak {large['peak_memory_bytes'] / 2**20:.0f} MiB")
    for name, n, rec in rows:
        print(f"param_s_{name}_{size_name(n)}={rec['seconds']:.3f}")
        print(f"param_peak_mib_{name}_{size_name(n)}={rec['peak'] / 2**20:.0f}")
    for name in SWEEP:
        mine = [(n, r) for nm, n, r in rows if nm == name]
        print(f"param_time_exponent_{name}={slope([n for n, _ in mine], [r['seconds'] for _, r in mine]):.2f}")
        print(f"param_memory_exponent_{name}={slope([n for n, _ in mine], [r['peak'] for _, r in mine]):.2f}")
    if large is not None:
        print(f"large_tets={large['tets']}")
        print(f"large_s={large['times']['total']:.1f}")
        print(f"large_tets_per_s={large['tets'] / large['times']['total']:.0f}")
        print(f"large_bytes_per_tet={large['peak_memory_bytes'] / large['tets']:.0f}")
        print(f"large_inverted={large['inverted']}")
        print(f"large_min_q1={large['q1']['min']:.4f}")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
