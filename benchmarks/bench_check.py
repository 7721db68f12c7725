"""Where the time of ``meccano check`` goes: reading vs checking, per bundled surface.

    python benchmarks/bench_check.py [SURFACE ...] [--repeat N]

Prints the median over N runs of: our OBJ reader, meshio's OBJ reader (the peer, same run; it
fails on OBJ files whose texture indices outnumber the vertices, e.g. spot.obj), intake without
and with the self-intersection test. The wall time of the whole command (interpreter start and
imports included) is best measured with hyperfine:

    hyperfine -w 2 -r 15 -N 'meccano check data/surfaces/nefertiti.obj'
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from meccano import _core

DATA = Path(__file__).resolve().parent.parent / "data" / "surfaces"


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("surfaces", nargs="*", default=sorted(DATA.glob("*.obj")))
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    import meshio

    print(f"{'surface':22} {'tris':>7} {'read':>8} {'meshio':>8} {'ratio':>6} {'check':>8} {'check+SI':>9}  (median s)")
    for path in map(Path, args.surfaces):
        v, f, _ = _core.read_obj(str(path))
        t_read = median_time(lambda: _core.read_obj(str(path)), args.repeat)
        try:
            t_meshio = median_time(lambda: meshio.obj.read(str(path)), max(1, args.repeat // 2))
            peer = f"{t_meshio:8.3f} {t_meshio / t_read:6.1f}"
        except Exception as e:  # meshio's OBJ reader rejects some valid files
            peer = f"{'fails':>8} {'':6}" if e else ""
        t_check = median_time(lambda: _core.intake(v, f, 1e-7, False, False), args.repeat)
        t_full = median_time(lambda: _core.intake(v, f, 1e-7, True, False), args.repeat)
        print(f"{path.name:22} {len(f):7d} {t_read:8.3f} {peer} {t_check:8.3f} {t_full:9.3f}")


if __name__ == "__main__":
    main()
