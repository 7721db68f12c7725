"""Meshing many surfaces: ``meccano batch`` and :func:`meccano.batch`, on Dask's distributed
scheduler.

The inputs (files, folders searched for the surface formats, glob patterns) become one job each.
Jobs run on a ``dask.distributed`` cluster: a local one of N worker processes, or the scheduler
at an address. On its worker, each job meshes its surface in a child process of its own
(:mod:`meccano.batch_child`) under a time and a memory limit, so a hang, a crash or an
out-of-memory is that input's failure and the rest go on. The child writes into a scratch
folder; only a finished mesh is moved into the output folder, file by file with an atomic
rename, its record ``NAME.batch.json`` last. The record holds the input's content hash and the
options, so a rerun skips what is done (``force`` redoes all). Results: ``summary.csv``,
``summary.json`` and ``summary.md`` in the output folder, one row per input and totals.

With a remote scheduler the workers must see the inputs and the output folder at the same paths
(a shared file system) and have meccano installed.
"""
from __future__ import annotations

import contextlib
import csv
import glob
import hashlib
import io as _stdio
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from . import options as opt
from .io import atomic_output
from .surface import SURFACE_SUFFIXES

STATUSES = ("meshed", "refused", "failed", "timeout", "out-of-memory", "skipped")
#: The columns of the summary, in order.
COLUMNS = ("path", "status", "error_class", "error_message", "tetrahedra", "min_q1", "mean_q1", "hausdorff_rel",
           "seconds", "peak_memory_bytes", "output")
SCRATCH = ".meccano-batch-work"
RECORD = ".batch.json"


@dataclass
class Job:
    """One input: where it is, what its outputs are called and what identifies its result."""

    input: str
    name: str
    sha256: str
    options: dict
    previous: dict | None = field(default=None, repr=False)


# --- inputs ---------------------------------------------------------------------------------

def find_inputs(inputs) -> list[Path]:
    """Files named, files of the surface formats under folders (recursively), files matching glob
    patterns; in the order given, each once. A name that is neither a file, a folder nor a
    pattern matching something is an :class:`~meccano.OptionError`."""
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    found: list[Path] = []
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            hits = sorted(q for q in p.rglob("*") if q.is_file() and q.suffix.lower() in SURFACE_SUFFIXES
                          and not any(part.startswith(".") for part in q.relative_to(p).parts))
            if not hits:
                raise opt.OptionError(f"INPUT {p}: the folder holds no surface file ({', '.join(SURFACE_SUFFIXES)})")
        elif p.is_file():
            hits = [p]
        elif glob.has_magic(str(item)):
            hits = sorted(Path(q) for q in glob.glob(str(item), recursive=True) if Path(q).is_file())
            if not hits:
                raise opt.OptionError(f"INPUT {item}: the pattern matches no file")
        elif p.exists():
            raise opt.OptionError(f"INPUT {p}: not a regular file or folder")
        else:
            raise opt.OptionError(f"INPUT {p}: no such file or folder")
        found += hits
    seen, unique = set(), []
    for p in found:
        key = os.path.realpath(p)
        if key not in seen:
            seen.add(key)
            unique.append(p)
    return unique


def content_hash(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def output_names(paths) -> list[str]:
    """A file-name stem per input: its own stem, with a short hash of its path where two inputs
    share one (data/a/part.stl and data/b/part.stl)."""
    stems = [p.stem for p in paths]
    count = {s: stems.count(s) for s in stems}
    return [s if count[s] == 1 else f"{s}-{hashlib.sha1(os.path.realpath(p).encode()).hexdigest()[:8]}"
            for s, p in zip(stems, paths)]


# --- one job, on a worker ---------------------------------------------------------------------

def _rss(pid: int) -> int:
    import psutil

    try:
        return psutil.Process(pid).memory_info().rss
    except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
        return 0


def _kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError, AttributeError, OSError):
        proc.kill()
    proc.wait()


def _limit_address_space(pid: int, nbytes: int) -> None:
    """A backstop for allocations faster than the resident-memory watch: a cap on the child's
    address space, set above the memory limit (reservations such as thread stacks and the
    allocator's arenas are address space, not resident memory). Linux only; elsewhere the
    watch alone enforces the limit."""
    try:
        import resource

        resource.prlimit(pid, resource.RLIMIT_AS, (nbytes, nbytes))
    except (ImportError, AttributeError, OSError, ValueError):
        pass


def _signal_name(code: int) -> str:
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"


def run_job(job: Job, out_dir: str, timeout: float | None, memory_limit: int | None, threads: int) -> dict:
    """Mesh one input in a child process (on a Dask worker); returns its summary row. Outputs
    appear in ``out_dir`` only complete; whatever happens, the job's scratch folder is removed."""
    out = Path(out_dir)
    scratch = out / SCRATCH / f"{job.name}.{uuid.uuid4().hex[:12]}"
    scratch.mkdir(parents=True)
    row = {"path": job.input, "status": "failed", "error_class": "", "error_message": "", "output": ""}
    t0 = time.perf_counter()
    peak = 0
    try:
        spec = {"input": job.input, "scratch": str(scratch), "name": job.name, "format": job.options["format"],
                "png": job.options["png"], "mesh": job.options["mesh"]}
        (scratch / "job.json").write_text(json.dumps(spec))
        env = dict(os.environ, RAYON_NUM_THREADS=str(threads), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
                   MKL_NUM_THREADS="1", TQDM_DISABLE="1", MPLBACKEND="Agg")
        with open(scratch / "stderr.txt", "wb") as err:
            proc = subprocess.Popen([sys.executable, "-m", "meccano.batch_child", str(scratch / "job.json")],
                                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err, env=env,
                                    start_new_session=True)
            if memory_limit:
                _limit_address_space(proc.pid, 2 * memory_limit + (1 << 30))
            killed = None
            while proc.poll() is None:
                elapsed = time.perf_counter() - t0
                rss = _rss(proc.pid)
                peak = max(peak, rss)
                if timeout is not None and elapsed > timeout:
                    killed = "timeout"
                elif memory_limit and rss > memory_limit:
                    killed = "out-of-memory"
                if killed:
                    _kill_group(proc)
                    break
                time.sleep(0.02 if elapsed < 1 else 0.1)
        stderr_tail = (scratch / "stderr.txt").read_text(errors="replace").strip().splitlines()[-5:]
        result_file = scratch / "result.json"
        if killed == "timeout":
            row.update(status="timeout", error_class="Timeout", error_message=f"killed after {timeout:g} s")
        elif killed == "out-of-memory":
            row.update(status="out-of-memory", error_class="MemoryLimit",
                       error_message=f"killed at {peak / 2**20:.0f} MiB resident (limit {memory_limit / 2**20:.0f} MiB)")
        elif result_file.is_file():
            rec = json.loads(result_file.read_text())
            row.update({k: rec[k] for k in rec if k in COLUMNS})
            if rec["status"] == "meshed":
                row["output"] = _publish(job, scratch, out, rec)
        elif any("memory allocation" in line for line in stderr_tail):
            row.update(status="out-of-memory", error_class="MemoryLimit", error_message=stderr_tail[-1])
        else:
            code = proc.returncode
            row.update(status="failed", error_class=_signal_name(code) if code < 0 else f"exit status {code}",
                       error_message=" | ".join(stderr_tail)[-400:] or "the mesher process ended without a result")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    row["seconds"] = time.perf_counter() - t0
    row.setdefault("peak_memory_bytes", peak)
    if not row.get("peak_memory_bytes"):
        row["peak_memory_bytes"] = peak
    return row


def _publish(job: Job, scratch: Path, out: Path, rec: dict) -> str:
    """Moves a finished job's files into the output folder (each by an atomic rename) and writes
    its record last. Returns the mesh file's name."""
    for name in rec["files"]:
        os.replace(scratch / name, out / name)
    record = {"input": job.input, "input_sha256": job.sha256, "options": job.options, "files": rec["files"],
              "result": {k: rec.get(k) for k in COLUMNS if k in rec}}
    atomic_output(out / f"{job.name}{RECORD}", lambda tmp: Path(tmp).write_text(json.dumps(record, indent=1)))
    return rec["files"][0]


# --- the batch --------------------------------------------------------------------------------

def _previous(out: Path, job: Job) -> dict | None:
    """The record of a finished earlier run of this job, if its outputs are all there."""
    path = out / f"{job.name}{RECORD}"
    try:
        rec = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if rec.get("input_sha256") != job.sha256 or rec.get("options") != job.options:
        return None
    if not all((out / f).is_file() for f in rec.get("files", [])):
        return None
    return rec


def _forget(out: Path, job: Job) -> None:
    """Removes an outdated record (and the files it lists) before a job is redone, so the folder
    never presents an old result as this run's."""
    path = out / f"{job.name}{RECORD}"
    try:
        rec = json.loads(path.read_text())
    except (OSError, ValueError):
        return
    path.unlink(missing_ok=True)
    for f in rec.get("files", []):
        if "/" not in f and "\\" not in f:
            (out / f).unlink(missing_ok=True)


def batch(inputs, out, *, workers: int | None = None, scheduler: str | None = None, timeout: float | None = None,
          memory_limit: int | None = None, force: bool = False, png: bool = False, format: str = ".vtu",
          threads: int | None = None, progress: bool = True, eps: float | None = None, eps_rel: float | None = None,
          max_error: float | None = None, max_error_rel: float | None = None,
          fill_holes: bool = False, min_level: int = 9, polish_sweeps: int = 0, max_elements: int | None = None,
          log=None) -> list[dict]:
    """Mesh many surfaces; returns the results table (one dict per input, keys :data:`COLUMNS`).

    inputs: file paths, folders (searched recursively for .obj .stl .ply .off .vtk .vtu) or glob
    patterns. out: output folder (created): NAME.vtu (or ``format``), NAME.report.json,
    NAME.batch.json, with ``png`` NAME_section.png, NAME_quality.png, NAME_boundary.png, and
    summary.csv / .json / .md.
    workers: local Dask worker processes (default: the cores); scheduler: address of a running
    Dask scheduler instead. timeout: seconds per input; memory_limit: resident bytes per input.
    threads: engine threads per input (default: cores / workers locally, 1 on a scheduler).
    force: redo inputs already done with the same content and options.
    eps, eps_rel, max_error, max_error_rel, fill_holes, min_level, polish_sweeps, max_elements: as
    :func:`meccano.mesh`.
    log: where the dashboard address and totals are printed (default stderr; None when
    ``progress`` is False).
    Every option is checked before any work (:class:`meccano.OptionError`).
    """
    mesh_kw = dict(eps=eps, eps_rel=eps_rel, max_error=max_error, max_error_rel=max_error_rel,
                   fill_holes=bool(fill_holes), min_level=min_level)
    if polish_sweeps:
        # Only when asked, so the options hash (redo detection) of earlier runs is unchanged.
        mesh_kw["polish_sweeps"] = int(polish_sweeps)
    if max_elements is not None:
        mesh_kw["max_elements"] = max_elements
    opt.mesh_options(**{k: v for k, v in mesh_kw.items() if k != "fill_holes"})
    fmt = format if str(format).startswith(".") else f".{format}"
    if fmt.lower() not in opt.MESH_OUTPUT_FORMATS:
        raise opt.OptionError(f"--format {format!r}: use one of "
                              + ", ".join(f"{k[1:]} ({v})" for k, v in opt.MESH_OUTPUT_FORMATS.items()))
    if workers is not None:
        opt.integer_in("--workers", workers, 1)
    if workers is not None and scheduler is not None:
        raise opt.OptionError("give --workers (a local cluster) or --scheduler (a running one), not both")
    opt.positive("--timeout", timeout)
    if memory_limit is not None:
        opt.integer_in("--memory-limit", memory_limit, 1 << 20)
    if threads is not None:
        opt.integer_in("--threads", threads, 1)
    paths = find_inputs(inputs)
    out = opt.output_folder("--out", out)
    if log is None and progress:
        log = sys.stderr
    cores = os.cpu_count() or 1
    n_workers = workers or cores
    threads = threads or (1 if scheduler else max(1, cores // n_workers))

    options = {"mesh": mesh_kw, "format": fmt.lower(), "png": bool(png)}
    jobs = [Job(str(p), name, content_hash(p), options) for p, name in zip(paths, output_names(paths))]
    shutil.rmtree(out / SCRATCH, ignore_errors=True)  # left by a batch that was itself killed
    rows: dict[int, dict] = {}
    todo = []
    for i, job in enumerate(jobs):
        job.previous = None if force else _previous(out, job)
        if job.previous is not None:
            rows[i] = _skipped_row(job)
        else:
            _forget(out, job)
            todo.append(i)

    t0 = time.perf_counter()
    bar = None
    dashboard = None
    if todo:
        from dask.distributed import Client, LocalCluster, as_completed

        cluster = None
        futures = {}
        if scheduler is None:
            cluster = LocalCluster(n_workers=min(n_workers, len(todo)), threads_per_worker=1, processes=True,
                                   dashboard_address=":0", memory_limit=0)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as e:
                raise opt.OptionError(f"--scheduler {scheduler}: cannot connect ({e})") from None
        try:
            services = client.scheduler_info().get("services", {})
            if "dashboard" in services:
                dashboard = client.dashboard_link
                if log:
                    print(f"meccano batch: Dask dashboard at {dashboard}", file=log)
            bar = _progress(len(jobs), progress)
            for i in rows:
                _tick(bar, rows[i])
            # Largest inputs first: a long job started last would leave the other workers idle
            # at the end (longest-processing-time-first order; file size stands for the time).
            futures = {client.submit(run_job, jobs[i], str(out), timeout, memory_limit, threads, pure=False,
                                     priority=_input_size(jobs[i].input),
                                     key=f"meccano-batch-{jobs[i].name}-{uuid.uuid4().hex[:8]}"): i for i in todo}
            for fut in as_completed(futures):
                i = futures[fut]
                try:
                    rows[i] = fut.result()
                except Exception as e:  # the worker itself died or the task could not run
                    rows[i] = {"path": jobs[i].input, "status": "failed", "error_class": type(e).__name__,
                               "error_message": str(e)[:400], "output": ""}
                _tick(bar, rows[i])
        except BaseException:
            # Interrupted (Ctrl-C) or failed: no worker may go on writing into DIR. The jobs are
            # cancelled, and on a local cluster the running mesher processes killed, so the
            # workers close at once instead of waiting for their jobs. (On a remote scheduler a
            # running job ends on its worker, and cannot publish: its scratch folder is gone.)
            with contextlib.suppress(Exception):
                client.cancel(list(futures))
            if cluster is not None:
                _kill_mesher_children()
            _close(client, cluster, quiet=True)
            time.sleep(0.5)
            shutil.rmtree(out / SCRATCH, ignore_errors=True)
            raise
        _close(client, cluster)
    if bar is not None:
        bar.close()
    try:
        (out / SCRATCH).rmdir()
    except OSError:
        pass
    table = [_complete(rows[i]) for i in range(len(jobs))]
    meta = {"inputs": len(jobs), "wall_seconds": time.perf_counter() - t0, "workers": None if scheduler else n_workers,
            "scheduler": scheduler, "threads_per_input": threads, "timeout": timeout, "memory_limit": memory_limit,
            "options": options, "dashboard": dashboard}
    write_summary(out, table, meta)
    if log:
        tot = totals(table)
        print("meccano batch: " + ", ".join(f"{tot[s]} {s}" for s in STATUSES if tot[s]) +
              f" of {len(table)} in {meta['wall_seconds']:.1f} s; summary in {out / 'summary.md'}", file=log)
    return table


def _input_size(path: str) -> int:
    try:
        return os.path.getsize(path)
    except OSError:
        return 0


def _kill_mesher_children() -> None:
    """Kills this process's descendants that mesh an input (``meccano.batch_child``)."""
    import psutil

    procs = []
    for p in psutil.Process().children(recursive=True):
        try:
            if "meccano.batch_child" in p.cmdline():
                procs.append(p)
                p.kill()
        except psutil.Error:
            pass
    psutil.wait_procs(procs, timeout=5)


def _close(client, cluster, quiet: bool = False) -> None:
    """Closes the client and the local cluster. ``quiet``: after the processes were killed,
    where closing may fail and Dask's complaints about lost workers tell the user nothing."""
    if not quiet:
        client.close()
        if cluster is not None:
            cluster.close()
        return
    import logging

    muted = [logging.getLogger(n) for n in ("distributed", "tornado", "asyncio")]
    levels = [m.level for m in muted]
    for m in muted:
        m.setLevel(logging.CRITICAL + 1)
    try:
        with contextlib.suppress(Exception):
            client.close(timeout=5)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=5)
    finally:
        for m, lv in zip(muted, levels):
            m.setLevel(lv)


def _skipped_row(job: Job) -> dict:
    prev = job.previous.get("result", {})
    row = {k: prev.get(k) for k in COLUMNS}
    row.update(path=job.input, status="skipped", error_class="", error_message="",
               output=job.previous["files"][0])
    return row


def _complete(row: dict) -> dict:
    return {k: row.get(k, "" if k in ("error_class", "error_message", "output") else None) for k in COLUMNS}


def _progress(n: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=n, desc="meccano batch", unit="input")


def _tick(bar, row: dict) -> None:
    if bar is None:
        return
    bar.counts = getattr(bar, "counts", {})
    bar.counts[row["status"]] = bar.counts.get(row["status"], 0) + 1
    bar.set_postfix_str(", ".join(f"{k} {v}" for k, v in bar.counts.items()), refresh=False)
    bar.update(1)


# --- the summary ------------------------------------------------------------------------------

def totals(table: list[dict]) -> dict:
    """Counts by status and the figures over the meshed (and skipped, i.e. meshed earlier) inputs."""
    t = {s: sum(r["status"] == s for r in table) for s in STATUSES}
    done = [r for r in table if r["status"] in ("meshed", "skipped") and r.get("tetrahedra")]
    tets = sum(r["tetrahedra"] for r in done)
    t.update(inputs=len(table), tetrahedra=tets,
             min_q1=min((r["min_q1"] for r in done), default=None),
             mean_q1=(sum(r["mean_q1"] * r["tetrahedra"] for r in done) / tets) if tets else None,
             max_hausdorff_rel=max((r["hausdorff_rel"] for r in done), default=None),
             seconds=sum(r["seconds"] or 0.0 for r in table if r["status"] != "skipped"),
             peak_memory_bytes=max((r["peak_memory_bytes"] or 0 for r in table), default=0))
    return t


def write_summary(out: Path, table: list[dict], meta: dict) -> dict:
    """summary.csv (rows, then a TOTAL row), summary.json ({rows, totals, run}) and summary.md,
    each written atomically. Returns the totals."""
    tot = totals(table)
    counts = "; ".join(f"{s} {tot[s]}" for s in STATUSES)
    total_row = {"path": f"TOTAL ({tot['inputs']} inputs)", "status": counts, "error_class": "", "error_message": "",
                 "tetrahedra": tot["tetrahedra"], "min_q1": tot["min_q1"], "mean_q1": tot["mean_q1"],
                 "hausdorff_rel": tot["max_hausdorff_rel"], "seconds": tot["seconds"],
                 "peak_memory_bytes": tot["peak_memory_bytes"], "output": ""}
    buf = _stdio.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in table + [total_row]:
        w.writerow({k: ("" if r[k] is None else r[k]) for k in COLUMNS})
    atomic_output(out / "summary.csv", lambda tmp: Path(tmp).write_text(buf.getvalue()))
    doc = {"rows": table, "totals": tot, "run": meta}
    atomic_output(out / "summary.json", lambda tmp: Path(tmp).write_text(json.dumps(doc, indent=1)))
    atomic_output(out / "summary.md", lambda tmp: Path(tmp).write_text(summary_markdown(table, tot, meta)))
    return tot


def _fmt(x, spec: str) -> str:
    return "" if x is None or x == "" else format(x, spec)


def summary_markdown(table: list[dict], tot: dict, meta: dict) -> str:
    lines = ["# meccano batch", "",
             f"{tot['inputs']} inputs, wall time {meta['wall_seconds']:.1f} s, "
             + (f"{meta['workers']} local workers" if meta.get("workers") else f"scheduler {meta['scheduler']}")
             + f", {meta['threads_per_input']} engine thread(s) per input"
             + (f", timeout {meta['timeout']:g} s" if meta.get("timeout") else "")
             + (f", memory limit {meta['memory_limit'] / 2**20:.0f} MiB" if meta.get("memory_limit") else "") + ".", "",
             "| path | status | error | tetrahedra | min q1 | mean q1 | Hausdorff / diagonal | s | peak MiB |",
             "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in table + [None]:
        if r is None:
            r = {"path": "**total**", "status": ", ".join(f"{tot[s]} {s}" for s in STATUSES if tot[s]),
                 "error_class": "", "error_message": "", "tetrahedra": tot["tetrahedra"], "min_q1": tot["min_q1"],
                 "mean_q1": tot["mean_q1"], "hausdorff_rel": tot["max_hausdorff_rel"], "seconds": tot["seconds"],
                 "peak_memory_bytes": tot["peak_memory_bytes"]}
        err = f"{r['error_class']}: {r['error_message']}" if r["error_class"] else ""
        err = err.replace("|", "\\|").replace("\n", " ")
        if len(err) > 160:
            err = err[:157] + "..."
        mib = r["peak_memory_bytes"] / 2**20 if r.get("peak_memory_bytes") else None
        lines.append(f"| {r['path']} | {r['status']} | {err} | {_fmt(r['tetrahedra'], 'd')} | {_fmt(r['min_q1'], '.3f')} "
                     f"| {_fmt(r['mean_q1'], '.3f')} | {_fmt(r['hausdorff_rel'], '.2%')} | {_fmt(r['seconds'], '.1f')} "
                     f"| {_fmt(mib, '.0f')} |")
    return "\n".join(lines) + "\n"
