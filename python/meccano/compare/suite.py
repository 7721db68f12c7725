"""A whole comparison on one surface: every method in its own process, every mesh measured by
meccano's metrics and checked against the input, SUS on the peer meshes (the paper's Tables
5-6) and the peers fed meccano's own boundary (Table 7)."""
from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import numpy as np

from .. import _core
from ..quality import quality_report
from . import checks
from .methods import Method, versions
from .runner import OK, Run, run_method, write_input


def load_surface(path, fill_holes: bool = False):
    """Read a surface for the peers through meccano's surface intake (``read_surface``: cleaning,
    exact checks, outward orientation; ``fill_holes`` closes holes).

    Returns (vertices #V by 3 float64, faces #F by 3 int64 with outward normals, info dict).
    Raises the intake's typed errors (SurfaceReadError, SurfaceError) for a bad file or surface.
    """
    from ..surface import read_surface

    path = Path(path)
    s = read_surface(path, fill_holes=fill_holes)
    v, f = np.asarray(s.vertices, dtype=np.float64), np.asarray(s.faces, dtype=np.int64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    info = {"source": str(path), "name": path.stem, "vertices": int(len(v)), "faces": int(len(f)),
            "intake": "meccano.read_surface" + (", holes filled" if fill_holes else ""),
            "bbox_min": lo.tolist(), "bbox_max": hi.tolist(), "volume": checks.enclosed_volume(v, f)}
    return v, f, info


def machine() -> dict:
    """What the timings were measured on."""
    cpu = next((ln.split(":", 1)[1].strip() for ln in _lines("/proc/cpuinfo") if ln.startswith("model name")), "")
    mem = next((ln.split(":", 1)[1].strip() for ln in _lines("/proc/meminfo") if ln.startswith("MemTotal")), "")
    return {"platform": platform.platform(), "python": platform.python_version(), "cpu": cpu or platform.processor(),
            "cores": os.cpu_count(), "memory": mem, "load_average_at_start": list(os.getloadavg()),
            "date_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}


def _lines(path):
    try:
        return Path(path).read_text().splitlines()
    except OSError:
        return []


def _entry(run: Run, vertices, faces, label_suffix: str = ""):
    """JSON entry of a run, with the mesh measured and checked; also (points, tets, q) or None."""
    m = run.method
    e = {"key": m.key, "peer": m.peer, "label": m.label + label_suffix, "options": m.options,
         "keeps_surface_promised": m.keeps_surface, "status": run.status, "reason": run.reason,
         "seconds": run.seconds, "process_seconds": run.process_seconds}
    if run.status != OK:
        return e, None
    try:
        points, tets, rep, flipped, unused = checks.normalise(run.points, run.tets)
    except ValueError as err:
        e.update(status="failed", reason=f"invalid output: {err}")
        return e, None
    e.update(report=rep, orientation_flipped=flipped, unused_points_dropped=unused,
             surface=checks.surface_check(points, tets, vertices, faces))
    return e, (points, tets, checks.qualities(points, tets))


def smooth_entry(entry: dict, points, tets, sweeps: int) -> tuple[dict, np.ndarray]:
    """SUS with the boundary fixed on a peer mesh (the paper's Tables 5-6): ``sweeps`` sweeps,
    no early stop. Returns the JSON entry and the new per-element qualities."""
    from ..smooth import smooth

    t0 = time.perf_counter()
    new, log = smooth(points, tets, sweeps=sweeps, tolerance=0.0)
    seconds = time.perf_counter() - t0
    bnd = np.unique(_core.tet_boundary_faces(np.ascontiguousarray(tets, dtype=np.int64)))
    moved = int(np.any(new[bnd] != points[bnd], axis=1).sum())
    return ({"key": entry["key"] + "+sus", "base": entry["key"], "label": entry["label"] + " + SUS",
             "sweeps": len(log) - 1, "stop": log[-1]["stop"], "seconds": seconds,
             "report": quality_report(new, tets, auto_orient=False), "boundary_nodes_moved": moved},
            checks.qualities(new, tets))


def run_all(vertices, faces, methods: list[Method], workdir, timeout: float = 600.0, sus_sweeps: int = 5,
            table7: bool = True, progress=print, on_mesh=None):
    """Run a comparison. vertices #V by 3, faces #F by 3 (closed, outward); methods in table order;
    workdir: keeps each run's output log; timeout: seconds per run; sus_sweeps: 0 skips SUS;
    table7: feed meccano's boundary to the surface-keeping peers; on_mesh(key, points, tets):
    called for every measured mesh (e.g. to save it).

    Returns (results dict, qualities: label -> #T by 3 array of (q1, q2, q3))."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    src = write_input(workdir / "input.npz", vertices, faces)
    results = {"machine": machine(), "versions": versions(), "timeout_s": timeout, "sus_sweeps": sus_sweeps,
               "runs": [], "sus": [], "table7": None}
    quals = {}
    boundary_source = None
    for m in methods:
        progress(f"running {m.label} ...")
        e, mesh = _entry(run_method(m, src, workdir, timeout), vertices, faces)
        results["runs"].append(e)
        progress(f"  {_status_line(e)}")
        if mesh is None:
            continue
        quals[e["label"]] = mesh[2]
        if on_mesh:
            on_mesh(m.key, mesh[0], mesh[1])
        if m.peer == "meccano" and boundary_source is None:
            boundary_source = (e, mesh[0], mesh[1])
        if m.smooth and sus_sweeps > 0:
            s, q = smooth_entry(e, mesh[0], mesh[1], sus_sweeps)
            results["sus"].append(s)
            quals[s["label"]] = q
            progress(f"  + SUS: mean q1 {e['report']['q1']['mean']:.4f} -> {s['report']['q1']['mean']:.4f} "
                     f"({s['seconds']:.1f} s)")
    src.unlink(missing_ok=True)
    if table7 and boundary_source is not None:
        peers = [m for m in methods if m.keeps_surface and m.peer != "meccano"]
        results["table7"] = feed_boundary(boundary_source, peers, workdir, timeout, progress, quals)
    return results, quals


def feed_boundary(source, methods, workdir, timeout, progress=print, quals=None) -> dict:
    """The paper's Table 7: the boundary triangulation of one mesh (source = (entry, points,
    tets)) given as the input surface to other methods. Returns {source, surface, runs}; the
    qualities of the new meshes go into ``quals`` (label + " [on meccano's boundary]")."""
    entry, points, tets = source
    bf = _core.tet_boundary_faces(np.ascontiguousarray(tets, dtype=np.int64))
    used, inv = np.unique(bf, return_inverse=True)
    v, f = points[used], inv.reshape(-1, 3)
    src = write_input(Path(workdir) / "boundary.npz", v, f)
    out = {"source": entry["key"], "source_label": entry["label"],
           "surface": {"vertices": int(len(v)), "faces": int(len(f))}, "runs": [entry]}
    for m in methods:
        progress(f"running {m.label} on {entry['label']}'s boundary ...")
        e, mesh = _entry(run_method(m, src, workdir, timeout), v, f)
        out["runs"].append(e)
        if mesh is not None and quals is not None:
            quals[f"{e['label']} [on meccano's boundary]"] = mesh[2]
        progress(f"  {_status_line(e)}")
    src.unlink(missing_ok=True)
    return out


def _status_line(e: dict) -> str:
    if e["status"] != OK:
        return f"{e['status']}: {e['reason']}"
    r = e["report"]
    return (f"ok: {r['tets']} tets in {e['seconds']:.2f} s, min/mean q1 {r['q1']['min']:.4f}/{r['q1']['mean']:.4f}, "
            f"inverted {r['inverted']}, surface kept {e['surface']['surface_kept']}")
