"""Run one meshing method in a subprocess with a time limit and record what happened."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .methods import Method

OK, FAILED, TIMEOUT, MISSING = "ok", "failed", "timeout", "missing"


@dataclass
class Run:
    """Outcome of one method. status: ok / failed / timeout / missing; reason says why it is not
    ok; seconds: wall time of the meshing call as the method measured it (None unless ok);
    process_seconds: wall time of the whole subprocess; points #P by 3 and tets #T by 4 (ok only)."""
    method: Method
    status: str
    reason: str = ""
    seconds: float | None = None
    process_seconds: float | None = None
    points: np.ndarray | None = None
    tets: np.ndarray | None = None


def write_input(path, vertices, faces) -> Path:
    """Store a surface for the workers. vertices #V by 3, faces #F by 3."""
    path = Path(path)
    with open(path, "wb") as f:
        np.savez(f, vertices=np.asarray(vertices, dtype=np.float64), faces=np.asarray(faces, dtype=np.int64))
    return path


def _failure_reason(rc: int, log: Path) -> str:
    lines = [ln for ln in log.read_text(errors="replace").splitlines() if ln.strip()] if log.exists() else []
    errors = [ln for ln in lines if ln.startswith("error: ")]
    if errors:
        return errors[-1][len("error: "):]
    if rc < 0:
        try:
            name = signal.Signals(-rc).name
        except ValueError:
            name = f"signal {-rc}"
        return f"crashed ({name})" + (f"; last output: {lines[-1][:200]}" if lines else "")
    return f"exit code {rc}" + (f"; last output: {lines[-1][:200]}" if lines else "")


def run_method(method: Method, input_npz, workdir, timeout: float) -> Run:
    """Run ``method`` on the surface in ``input_npz`` in a fresh Python process.

    workdir: where the result (KEY.npz) and the process output (KEY.log) go.
    timeout: seconds of wall time before the process group is killed.
    A missing peer is not started. Never raises for anything the method does.
    """
    if not method.available():
        return Run(method, MISSING, method.missing_reason())
    workdir = Path(workdir).resolve()
    out, log = workdir / f"{method.key}.npz", workdir / f"{method.key}.log"
    out.unlink(missing_ok=True)
    cmd = [sys.executable, "-m", "meccano.compare.worker", method.module, json.dumps(method.options),
           str(Path(input_npz).resolve()), str(out)]
    env = dict(os.environ)
    # The worker imports what this process can import (a test may add a module to sys.path).
    env["PYTHONPATH"] = os.pathsep.join([os.path.abspath(p) for p in sys.path if p] +
                                        [env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    t0 = time.perf_counter()
    # A scratch working folder, removed afterwards: some peers leave files behind (fTetWild
    # writes __tracked_surface.stl into its working folder).
    with open(log, "wb") as lf, tempfile.TemporaryDirectory(dir=workdir, prefix=f".{method.key}.") as scratch:
        proc = subprocess.Popen(cmd, stdout=lf, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                                cwd=scratch, start_new_session=True)
        try:
            rc = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:  # it ended just now
                pass
            proc.wait()
            return Run(method, TIMEOUT, f"no result within the time limit of {timeout:g} s",
                       process_seconds=time.perf_counter() - t0)
    elapsed = time.perf_counter() - t0
    if rc != 0 or not out.exists():
        return Run(method, FAILED, _failure_reason(rc, log), process_seconds=elapsed)
    with np.load(out) as data:
        points, tets, seconds = data["points"], data["tets"], float(data["seconds"])
    out.unlink()
    return Run(method, OK, seconds=seconds, process_seconds=elapsed, points=points, tets=tets)
