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
from .._core import MeccanoError
from ..quality import quality_report
from . import checks
from .methods import Method, versions
from .runner import OK, Run, run_method, write_input


def load_surface(path, fill_holes: bool = False):
    """Read a closed surface for the peers. Uses meccano's surface intake (``read_surface``) when
    this build has it; otherwise meshio, with exactly coincident vertices merged.

    Returns (vertices #V by 3 float64, faces #F by 3 int64 with outward normals, info dict).
    Raises MeccanoError for a surface that is not closed (naming the open edges) or unreadable.
    """
    path = Path(path)
    try:
        from ..surface import read_surface
    except ImportError:
        read_surface = None
    if read_surface is not None:
        s = read_surface(path, fill_holes=fill_holes)
        v, f = np.asarray(s.vertices, dtype=np.float64), np.asarray(s.faces, dtype=np.int64)
        intake = "meccano.read_surface" + (" (holes filled)" if fill_holes else "")
    else:
        if fill_holes:
            raise MeccanoError("--fill-holes needs meccano's surface intake (meccano.read_surface), "
                               "which this build does not have")
        points, tris = _read_fallback(path)
        v, inv = np.unique(points, axis=0, return_inverse=True)
        f = inv.ravel()[tris]
        f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
        intake = "meshio, exactly coincident vertices merged"
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, count = np.unique(edges, axis=0, return_counts=True)
    if (count != 2).any():
        raise MeccanoError(f"{path}: not a closed manifold surface ({int((count == 1).sum())} open edges, "
                           f"{int((count > 2).sum())} edges in more than two triangles); try --fill-holes")
    if checks.enclosed_volume(v, f) < 0:
        f = f[:, ::-1].copy()
    lo, hi = v.min(axis=0), v.max(axis=0)
    info = {"source": str(path), "name": path.stem, "intake": intake, "vertices": int(len(v)), "faces": int(len(f)),
            "bbox_min": lo.tolist(), "bbox_max": hi.tolist(), "volume": checks.enclosed_volume(v, f)}
    return v, f, info


def _read_fallback(path: Path):
    """Points (#P by 3) and triangles (#F by 3) of a surface file, for builds without surface
    intake: OBJ by a plain reading of its v and f lines (meshio's OBJ reader rejects files whose
    texture coordinates outnumber the vertices, e.g. UV seams), anything else by meshio."""
    if path.suffix.lower() == ".obj":
        if not path.is_file():
            raise MeccanoError(f"{path}: no such file")
        pts, tris = [], []
        with open(path, errors="replace") as fh:
            for n, line in enumerate(fh, 1):
                w = line.split()
                try:
                    if w and w[0] == "v":
                        pts.append([float(x) for x in w[1:4]])
                    elif w and w[0] == "f":
                        ids = [int(t.split("/")[0]) for t in w[1:]]
                        ids = [i - 1 if i > 0 else len(pts) + i for i in ids]
                        tris += [[ids[0], ids[k], ids[k + 1]] for k in range(1, len(ids) - 1)]
                except ValueError:
                    raise MeccanoError(f"{path}, line {n}: cannot read {line.strip()[:60]!r}") from None
        tris = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
        if len(tris) and (tris.min() < 0 or tris.max() >= len(pts)):
            raise MeccanoError(f"{path}: a face refers to a vertex that does not exist")
        if not len(tris):
            raise MeccanoError(f"{path}: no triangles in this file")
        return np.asarray(pts, dtype=np.float64).reshape(-1, 3), tris
    from ..io import read_meshio

    m = read_meshio(path)
    tris = [c.data for c in m.cells if c.type == "triangle"]
    if not tris:
        raise MeccanoError(f"{path}: no triangles in this file")
    return np.asarray(m.points, dtype=np.float64)[:, :3], np.vstack(tris).astype(np.int64)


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
