"""meccano batch on a real local Dask cluster of 2 workers: good, bad and hanging inputs each get
their status, a rerun skips what was done, an input killed mid-way leaves nothing behind."""
from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import meccano
from meccano.batch import RECORD, SCRATCH, STATUSES
from meccano.options import OptionError

sys.path.insert(0, str(Path(__file__).resolve().parent))
from batch_surfaces import uv_sphere, write_obj  # noqa: E402

FAST = dict(min_level=3, eps_rel=1e-4, progress=False)
TIMEOUT = 6.0


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    write_obj(d / "ball.obj", *uv_sphere(8, 12, (1.0, 0.8, 0.6)))
    v, f = uv_sphere(6, 10, (3.0, 1.0, 1.0))
    (d / "sub").mkdir()
    write_obj(d / "sub" / "cigar.obj", v * 1e-3 + 50.0, f)  # small and off the origin
    v, f = uv_sphere(8, 12)
    write_obj(d / "open.obj", v, f[:-2])                   # two triangles missing: a hole
    nan = v.copy()
    nan[3, 1] = np.nan
    write_obj(d / "nan.obj", nan, f)
    (d / "empty.obj").write_text("")
    (d / "cut.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\n")  # ends in the header
    # Meshing this takes far longer than TIMEOUT: with the timeout it stands for a hang (a
    # 210 x 420 sphere meshed within 6 s on a quiet machine once Pi's index was bounded).
    write_obj(d / "slow.obj", *uv_sphere(420, 840))
    return d


EXPECTED = {
    "ball.obj": ("meshed", ""),
    "cigar.obj": ("meshed", ""),
    "open.obj": ("refused", "OpenSurfaceError"),
    "nan.obj": ("refused", "InvalidSurfaceDataError"),
    "empty.obj": ("refused", None),
    "cut.ply": ("refused", "SurfaceReadError"),
    "slow.obj": ("timeout", "Timeout"),
}


def _by_name(table):
    return {Path(r["path"]).name: r for r in table}


def test_good_bad_and_hanging_inputs_each_get_their_status(inputs, tmp_path):
    out = tmp_path / "out"
    table = meccano.batch([inputs], out, workers=2, timeout=TIMEOUT, **FAST)
    rows = _by_name(table)
    assert set(rows) == set(EXPECTED)
    for name, (status, cls) in EXPECTED.items():
        assert rows[name]["status"] == status, (name, rows[name])
        if cls is not None:
            assert rows[name]["error_class"] == cls, (name, rows[name])
    assert issubclass(getattr(meccano.surface, rows["empty.obj"]["error_class"]), meccano.MeccanoError)
    for name in ("ball.obj", "cigar.obj"):
        r = rows[name]
        assert r["tetrahedra"] > 0 and 0 < r["min_q1"] <= r["mean_q1"] <= 1 and r["hausdorff_rel"] < 0.2
        stem = Path(name).stem
        pts = meccano.io.read_tet_mesh(out / f"{stem}.vtu")[0]
        assert len(pts) > 0 and (out / f"{stem}.report.json").is_file() and (out / f"{stem}{RECORD}").is_file()
    assert np.allclose(meccano.io.read_tet_mesh(out / "cigar.vtu")[0].mean(0), 50.0, atol=1e-3)
    assert "hole" in rows["open.obj"]["error_message"]
    # The input killed mid-way left nothing: no mesh, no record, no temporary file.
    leftovers = [p.name for p in out.rglob("*") if p.name.startswith(("slow", ".slow")) or SCRATCH in p.parts]
    assert leftovers == []
    assert not (out / SCRATCH).exists()
    # The summaries: one row per input, then the totals.
    with open(out / "summary.csv") as fh:
        csv_rows = list(csv.DictReader(fh))
    assert [r["path"] for r in csv_rows[:-1]] == [r["path"] for r in table]
    assert csv_rows[-1]["path"].startswith("TOTAL") and "meshed 2" in csv_rows[-1]["status"]
    doc = json.loads((out / "summary.json").read_text())
    assert doc["totals"]["meshed"] == 2 and doc["totals"]["refused"] == 4 and doc["totals"]["timeout"] == 1
    assert doc["totals"]["tetrahedra"] == rows["ball.obj"]["tetrahedra"] + rows["cigar.obj"]["tetrahedra"]
    md = (out / "summary.md").read_text()
    assert "| sub/cigar.obj" in md.replace(str(inputs) + "/", "") and "**total**" in md

    # A rerun with the same options, on a running scheduler, skips what was done and redoes the
    # rest; a changed input is redone; --force redoes all.
    from dask.distributed import LocalCluster

    quick = [inputs / "ball.obj", inputs / "sub", str(inputs / "*.ply"), inputs / "open.obj"]
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as cluster:
        again = _by_name(meccano.batch(quick, out, scheduler=cluster.scheduler_address, **FAST))
        assert {k: r["status"] for k, r in again.items()} == {
            "ball.obj": "skipped", "cigar.obj": "skipped", "cut.ply": "refused", "open.obj": "refused"}
        assert again["ball.obj"]["tetrahedra"] == rows["ball.obj"]["tetrahedra"]
        changed = inputs / "sub" / "cigar.obj"
        write_obj(changed, *uv_sphere(7, 10, (3.0, 1.0, 1.0)))
        third = _by_name(meccano.batch(quick[:2], out, scheduler=cluster.scheduler_address, **FAST))
        assert third["ball.obj"]["status"] == "skipped" and third["cigar.obj"]["status"] == "meshed"
        other = _by_name(meccano.batch(quick[:2], out, scheduler=cluster.scheduler_address, **{**FAST, "eps_rel": 2e-4}))
        assert other["ball.obj"]["status"] == "meshed"  # other options: not the same result
        forced = meccano.batch(quick[:2], out, scheduler=cluster.scheduler_address, force=True, **{**FAST, "eps_rel": 2e-4})
        assert [r["status"] for r in forced] == ["meshed", "meshed"]


def test_an_input_over_the_memory_limit_is_killed(inputs, tmp_path):
    out = tmp_path / "out"
    table = meccano.batch([inputs / "slow.obj", inputs / "ball.obj"], out, workers=2, timeout=60,
                          memory_limit=120 * 2**20, **FAST)
    rows = _by_name(table)
    assert rows["slow.obj"]["status"] == "out-of-memory", rows["slow.obj"]
    assert rows["ball.obj"]["status"] == "meshed"
    assert sorted(p.name for p in out.iterdir() if p.name.startswith("slow")) == []


def test_the_command_line(inputs, tmp_path):
    out = tmp_path / "cli"
    cmd = [sys.executable, "-m", "meccano", "batch", str(inputs / "ball.obj"), str(inputs / "open.obj"),
           "--out", str(out), "--workers", "2", "--min-level", "3", "--eps-rel", "1e-4", "--quiet", "--format", "msh"]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert run.returncode == 1, run.stderr  # one input refused
    assert "open.obj: refused: OpenSurfaceError" in run.stderr and "Traceback" not in run.stderr
    assert (out / "ball.msh").is_file() and not (out / "open.msh").exists()
    statuses = [r["status"] for r in json.loads((out / "summary.json").read_text())["rows"]]
    assert statuses == ["meshed", "refused"] and set(statuses) <= set(STATUSES)


@pytest.mark.parametrize("kwargs, needle", [
    (dict(format="xyz"), "--format"),
    (dict(timeout=0), "--timeout"),
    (dict(workers=0), "--workers"),
    (dict(workers=2, scheduler="tcp://127.0.0.1:1"), "not both"),
    (dict(min_level=-1), "min-level"),
    (dict(memory_limit=10), "--memory-limit"),
])
def test_options_are_checked_before_any_work(inputs, tmp_path, kwargs, needle):
    with pytest.raises(OptionError, match=needle):
        meccano.batch([inputs / "ball.obj"], tmp_path / "o", progress=False, **kwargs)
    assert not (tmp_path / "o").exists()


def test_inputs_that_name_nothing_are_refused_up_front(tmp_path):
    with pytest.raises(OptionError, match="no such file"):
        meccano.batch([tmp_path / "missing.obj"], tmp_path / "o", progress=False)
    with pytest.raises(OptionError, match="matches no file"):
        meccano.batch([str(tmp_path / "*.stl")], tmp_path / "o", progress=False)


def test_an_interrupted_batch_leaves_no_partial_output_and_no_process(inputs, tmp_path):
    import os
    import signal
    import time

    import psutil

    out = tmp_path / "interrupted"
    cmd = [sys.executable, "-m", "meccano", "batch", str(inputs / "ball.obj"), str(inputs / "slow.obj"),
           "--out", str(out), "--workers", "2", "--min-level", "3", "--eps-rel", "1e-4", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not (out / f"ball{RECORD}").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    assert (out / f"ball{RECORD}").exists(), "the small input should finish while the big one runs"
    proc.send_signal(signal.SIGINT)  # Ctrl-C while slow.obj is being meshed
    t_int = time.time()
    _, err = proc.communicate(timeout=60)
    assert time.time() - t_int < 30, "Ctrl-C must stop the batch promptly"
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    time.sleep(1.5)
    assert sorted(p.name for p in out.iterdir()) == ["ball.batch.json", "ball.report.json", "ball.vtu"]
    left = [p for p in psutil.process_iter(["cmdline"]) if any(str(out) in (a or "") for a in (p.info["cmdline"] or []))]
    assert left == [], [p.info["cmdline"] for p in left]
    assert os.path.getsize(out / "ball.vtu") > 0
