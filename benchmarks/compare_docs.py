"""Regenerate docs/benchmarks.md: ``meccano compare`` on nefertiti, the hole-filled bunny, spot
and fandisk (data/surfaces/), each into docs/benchmarks/<name>/, then one page with the summary,
SUS and Table 7 tables of every surface and links to the full reports and pictures.

    python benchmarks/compare_docs.py [--only nefertiti spot] [--timeout 900] [-- extra compare options]

Needs the compare extra (pip install -e .[compare]). Timings are wall clock on the machine that
ran it (named in every report); a loaded machine makes every method slower.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SURFACES = [("nefertiti", "nefertiti.obj", []), ("bunny", "stanford-bunny.obj", ["--fill-holes"]),
            ("spot", "spot.obj", []), ("fandisk", "fandisk.obj", [])]
COMMAND = "python benchmarks/compare_docs.py"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", default=None, help="regenerate only these surfaces (others kept)")
    ap.add_argument("--timeout", default="900")
    ap.add_argument("extra", nargs="*", help="passed on to meccano compare (after --)")
    args = ap.parse_args()
    docs = ROOT / "docs" / "benchmarks"
    for name, file, opts in SURFACES:
        if args.only and name not in args.only:
            continue
        out = docs / name
        cmd = [sys.executable, "-m", "meccano", "compare", str(ROOT / "data" / "surfaces" / file), "--out", str(out),
               "--timeout", args.timeout, *opts, *args.extra]
        print("+", " ".join(cmd), flush=True)
        t0 = time.perf_counter()
        rc = subprocess.run(cmd).returncode
        out.mkdir(parents=True, exist_ok=True)
        (out / "status.txt").write_text(f"exit code {rc} after {time.perf_counter() - t0:.0f} s\n")
    write_page(docs)


def write_page(docs: Path) -> None:
    from meccano.compare import report

    lines = ["# Benchmarks: meccano and its peers on real surfaces", "",
             f"Regenerate everything with `{COMMAND}` (or one surface with `--only NAME`); it runs "
             "`meccano compare SURFACE --out docs/benchmarks/NAME` on each surface below. Every mesh is measured by "
             "meccano's own quality code (q1 mean ratio, q2 condition number, q3 minimal dihedral angle in degrees). "
             "Times are wall clock of the meshing call on the machine named in each report; that machine has 2 cores "
             "shared with other work, so times vary by up to 2x between runs.", ""]
    for name, file, opts in SURFACES:
        d = docs / name
        lines += [f"## {name} (`data/surfaces/{file}`{', ' + ' '.join(opts) if opts else ''})", ""]
        js = d / "report.json"
        if not js.exists():
            status = (d / "status.txt").read_text().strip() if (d / "status.txt").exists() else "not run yet"
            lines += [f"No report ({status}); see the command's output.", ""]
            continue
        res = json.loads(js.read_text())
        s, mach = res["surface"], res["machine"]
        lines += [f"{s['vertices']} vertices, {s['faces']} triangles (read by {s['intake']}). Run {mach['date_utc']} "
                  f"on {mach['cpu']} ({mach['cores']} cores), load average at start "
                  f"{mach['load_average_at_start'][0]:.1f}. Full report: [{name}/report.md]({'benchmarks/' + name}/report.md).", "",
                  *report.summary_table(res["runs"]), ""]
        bad = [r for r in res["runs"] if r["status"] != "ok"]
        if bad:
            lines += ["Did not complete:", "", *report.failures_table(res["runs"]), ""]
        if res["sus"]:
            lines += [f"SUS on the peer meshes ({res['sus_sweeps']} sweeps, boundary fixed; the paper's Tables 5-6):", "",
                      *report.sus_table(res), ""]
        if res.get("table7"):
            lines += ["Peers fed meccano's boundary (the paper's Table 7):", "", *report.summary_table(res["table7"]["runs"]), ""]
        mec = d / "meccano" / "report.json"
        if mec.exists():  # meccano's rows, when they were run after the peers (--peers meccano)
            m = json.loads(mec.read_text())
            if any(r["peer"] == "meccano" and r["status"] == "missing" for r in res["runs"]):
                lines += ["(The run above predates meccano's mesher in this build, hence its \"missing\" row.)", ""]
            lines += [f"meccano, run separately ({m['machine']['date_utc']}, `meccano compare ... --peers meccano "
                      f"--out docs/benchmarks/{name}/meccano`; report: [{name}/meccano/report.md](benchmarks/{name}/meccano/report.md)):", "",
                      *report.summary_table(m["runs"]), "", *report.failures_table(m["runs"]), ""]
            # A meccano-only run feeds its boundary to no peer: its Table 7 would be meccano alone.
            if m.get("table7") and any(r["peer"] != "meccano" for r in m["table7"]["runs"]):
                lines += ["Peers fed meccano's boundary (Table 7):", "", *report.summary_table(m["table7"]["runs"]), ""]
        lines += [f"![{name}: minimum qualities](benchmarks/{name}/{report.FIG4})",
                  f"![{name}: cumulative quality](benchmarks/{name}/{report.FIG5})", ""]
    (docs.parent / "benchmarks.md").write_text("\n".join(lines))
    print(f"wrote {docs.parent / 'benchmarks.md'}")


if __name__ == "__main__":
    main()
