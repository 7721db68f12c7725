"""The comparison's outputs: a markdown report in the paper's table layout, a JSON of every
figure, and the Fig. 4 (minimum qualities) and Fig. 5 (cumulative quality curves) pictures."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..io import atomic_output
from ..plots import minimum_qualities, quality_curves

THRESHOLDS = {"q1": ("0.1", "0.2", "0.3"), "q2": ("0.1", "0.2", "0.3"), "q3": ("10", "20", "30")}
CURVE_X = np.linspace(0.0, 1.0, 201)
FIG4, FIG5 = "fig4_min_quality.png", "fig5_quality_curves.png"


def _pct(rep, metric, key):
    return 100.0 * rep[metric]["below"][key] / rep["tets"] if rep["tets"] else 0.0


def _time(e):
    return f"{e['seconds']:.2f} s" if e.get("seconds") is not None else "-"


def _ok(entries):
    return [e for e in entries if e.get("report")]


def summary_table(entries) -> list[str]:
    """Per method: tetrahedra, time, min/mean q1, % q1 < 0.3, min q3 (the note's table)."""
    out = ["| Method | Tetrahedra | Time | min q1 | mean q1 | % q1 < 0.3 | min q3 (deg) | inverted | keeps input surface |",
           "| :--- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | :---: |"]
    for e in _ok(entries):
        r = e["report"]
        kept = e.get("surface", {}).get("surface_kept")
        out.append(f"| {e['label']} | {r['tets']} | {_time(e)} | {r['q1']['min']:.4f} | {r['q1']['mean']:.4f} | "
                   f"{_pct(r, 'q1', '0.3'):.3f} | {r['q3']['min']:.2f} | {r['inverted']} | "
                   f"{'-' if kept is None else ('yes' if kept else 'no')} |")
    return out


def features_table(entries) -> list[str]:
    """The paper's Tables 1-4, upper half."""
    out = ["| Strategy | Nodes | Tetrahedra | Boundary Nodes | Boundary Faces | Time |",
           "| :--- | ---: | ---: | ---: | ---: | ---: |"]
    for e in _ok(entries):
        r = e["report"]
        out.append(f"| {e['label']} | {r['nodes']} | {r['tets']} | {r['boundary_nodes']} | {r['boundary_faces']} | {_time(e)} |")
    return out


def quality_table(entries, metrics=("q1", "q2", "q3")) -> list[str]:
    """The paper's Tables 1-4, lower half (Tables 5-6 with metrics=("q1",)); q3 in degrees with
    thresholds 10, 20, 30 degrees."""
    out = ["| Strategy | | min q(T) | mean q(T) | #{T: q(T) < 0.1 / 10°} | #{T: q(T) < 0.2 / 20°} | #{T: q(T) < 0.3 / 30°} |",
           "| :--- | :--- | ---: | ---: | ---: | ---: | ---: |"]
    for e in _ok(entries):
        r = e["report"]
        for i, m in enumerate(metrics):
            cells = " | ".join(f"{r[m]['below'][k]} ({_pct(r, m, k):.3f}%)" for k in THRESHOLDS[m])
            digits = 2 if m == "q3" else 4
            out.append(f"| {e['label'] if i == 0 else ''} | {m} | {r[m]['min']:.{digits}f} | {r[m]['mean']:.{digits}f} | {cells} |")
    return out


def checks_table(entries) -> list[str]:
    out = ["| Method | orientation | inverted | closed boundary | input vertices kept | Steiner boundary nodes | "
           "input triangles kept | volume rel. diff |", "| :--- | :--- | ---: | :---: | ---: | ---: | ---: | ---: |"]
    for e in _ok(entries):
        s = e["surface"]
        out.append(f"| {e['label']} | {'flipped (listed negative)' if e['orientation_flipped'] else 'as given'} | "
                   f"{e['report']['inverted']} | {'yes' if s['closed_boundary'] else 'NO'} | {s['input_vertices_kept']} | "
                   f"{s['steiner_boundary_nodes']} | {s['input_faces_kept']} | {s['volume_rel_diff']:.2e} |")
    return out


def failures_table(entries) -> list[str]:
    bad = [e for e in entries if e["status"] != "ok"]
    if not bad:
        return ["Every method ran to completion."]
    out = ["| Method | status | reason |", "| :--- | :--- | :--- |"]
    out += [f"| {e['label']} | {e['status']} | {e['reason'].replace('|', '/')} |" for e in bad]
    return out


def sus_table(results) -> list[str]:
    """The paper's Tables 5-6: q1 of each peer mesh before and after SUS, boundary fixed."""
    base = {e["key"]: e for e in results["runs"]}
    out = ["| Strategy | min q1 | mean q1 | #{q1 < 0.1} | #{q1 < 0.2} | #{q1 < 0.3} | inverted | SUS time | boundary nodes moved |",
           "| :--- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for s in results["sus"]:
        for e, t, moved in ((base[s["base"]], "-", "-"), (s, f"{s['seconds']:.2f} s ({s['sweeps']} sweeps)",
                                                          s["boundary_nodes_moved"])):
            r = e["report"]
            cells = " | ".join(f"{r['q1']['below'][k]} ({_pct(r, 'q1', k):.3f}%)" for k in THRESHOLDS["q1"])
            out.append(f"| {e['label']} | {r['q1']['min']:.4f} | {r['q1']['mean']:.4f} | {cells} | {r['inverted']} | {t} | {moved} |")
    return out


def figures(results, quals) -> dict:
    """The data of Fig. 4 (minimum q1, q2, q3 per mesh) and Fig. 5 (percentage of elements with
    q1, q2 below x, for x on CURVE_X) for every measured mesh."""
    rows = {e["label"]: e["report"] for e in _ok(results["runs"]) + results["sus"]}
    if results.get("table7"):
        rows.update({f"{e['label']} [on meccano's boundary]": e["report"] for e in _ok(results["table7"]["runs"][1:])})
    fig4 = {k: {m: r[m]["min"] for m in ("q1", "q2", "q3")} for k, r in rows.items()}
    fig5 = {"x": CURVE_X.tolist(), "q1": {}, "q2": {}}
    for label, q in quals.items():
        for col, m in ((0, "q1"), (1, "q2")):
            v = np.sort(np.asarray(q)[:, col])
            fig5[m][label] = (100.0 * np.searchsorted(v, CURVE_X, side="left") / max(1, len(v))).tolist()
    return {"fig4_min_quality": fig4, "fig5_quality_curves": fig5}


def markdown(results, pictures: bool = True) -> str:
    """The report's text. pictures: link the Fig. 4 / Fig. 5 PNGs (there are none without a mesh)."""
    s, mach, ver = results["surface"], results["machine"], results["versions"]
    lines = [f"# meccano compare: {s['name']}", "",
             f"Input `{s['source']}`: {s['vertices']} vertices, {s['faces']} triangles (read by {s['intake']}); "
             f"bounding box {_vec(s['bbox_min'])} to {_vec(s['bbox_max'])}.", "",
             f"Machine: {mach['cpu']}, {mach['cores']} cores, {mach['memory']} memory; {mach['platform']}, "
             f"Python {mach['python']}; load average at start {', '.join(f'{x:.2f}' for x in mach['load_average_at_start'])}; "
             f"{mach['date_utc']}.", "",
             "Packages: " + ", ".join(f"{k} {v or 'not installed'}" for k, v in ver.items()) + ".", "",
             f"Each method ran in its own process with a time limit of {results['timeout_s']:g} s. Time is the wall "
             "time of the meshing call alone (no import, no reading). Every mesh is measured by meccano's one "
             "quality implementation: q1 mean ratio, q2 condition number, q3 minimal dihedral angle in degrees; "
             "meshes listed with negative orientation are flipped as a whole first, so inverted counts are real.", "",
             "## Summary", "", *summary_table(results["runs"]), "",
             "## Features (the paper's Tables 1-4)", "", *features_table(results["runs"]), "",
             "## Quality (the paper's Tables 1-4)", "", *quality_table(results["runs"]), "",
             "## Runs that did not complete", "", *failures_table(results["runs"]), "",
             "## Is it a mesh of the input?", "",
             "Boundary compared with the input triangulation by exact coordinates; the volume compared with the "
             "volume the input surface encloses.", "", *checks_table(results["runs"]), ""]
    if results["sus"]:
        lines += [f"## SUS on the peer meshes (the paper's Tables 5-6: {results['sus_sweeps']} sweeps, boundary fixed)", "",
                  *sus_table(results), ""]
    t7 = results.get("table7")
    if t7:
        lines += [f"## Peers fed meccano's boundary (the paper's Table 7)", "",
                  f"Input: the boundary of {t7['source_label']} ({t7['surface']['vertices']} vertices, "
                  f"{t7['surface']['faces']} triangles).", "",
                  *features_table(t7["runs"]), "", *quality_table(t7["runs"]), "", *failures_table(t7["runs"]), "",
                  *checks_table(t7["runs"][1:]), ""]
    else:
        lines += ["## Peers fed meccano's boundary (the paper's Table 7)", "",
                  "Not run: no meccano mesh in this comparison.", ""]
    lines += ["## Figures", ""]
    lines += ([f"Minimum qualities per mesh (Fig. 4): ![Fig. 4]({FIG4})", "",
               f"Cumulative frequency of q2 and q1 (Fig. 5): ![Fig. 5]({FIG5})", ""] if pictures
              else ["None: no method produced a mesh.", ""])
    return "\n".join(lines)


def _vec(v):
    return "(" + ", ".join(f"{x:.4g}" for x in v) + ")"


def write(results, quals, out_dir) -> dict:
    """Write report.md, report.json (results plus every figure's data) and the two PNGs into
    out_dir. Returns the paths by name."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = dict(results, figures=figures(results, quals))
    paths = {"json": out / "report.json", "markdown": out / "report.md", "fig4": out / FIG4, "fig5": out / FIG5}
    atomic_output(paths["json"], lambda tmp: Path(tmp).write_text(json.dumps(data, indent=1, default=_json_default)))
    atomic_output(paths["markdown"], lambda tmp: Path(tmp).write_text(markdown(results, pictures=bool(quals))))
    rows = data["figures"]["fig4_min_quality"]
    name = results["surface"]["name"]
    if rows:
        minimum_qualities(paths["fig4"], {k: {m: {"min": v} for m, v in r.items()} for k, r in rows.items()},
                          title=f"{name}: minimum qualities")
    if quals:
        quality_curves(paths["fig5"], quals, title=f"{name}: cumulative quality")
    return paths


def _json_default(x):
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
