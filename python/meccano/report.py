"""Text layout of quality reports, in the paper's Table 1 form; one formatter for every command."""
from __future__ import annotations


def _count(rep: dict, metric: str, key: str) -> str:
    n = rep[metric]["below"][key]
    pct = 100.0 * n / rep["tets"] if rep["tets"] else 0.0
    return f"{n} ({pct:.3f}%)"


def format_quality_table(rep: dict, title: str = "") -> str:
    lines = []
    if title:
        lines.append(title)
    lines.append(f"{'Nodes':>10} {'Tetrahedra':>11} {'Bnd nodes':>10} {'Bnd faces':>10} {'Inverted':>9}")
    lines.append(f"{rep['nodes']:>10} {rep['tets']:>11} {rep['boundary_nodes']:>10} "
                 f"{rep['boundary_faces']:>10} {rep['inverted']:>9}")
    if rep.get("orientation_flipped"):
        lines.append("(elements were mostly negatively oriented; measured with the orientation flipped)")
    lines.append(f"{'':4} {'min':>8} {'mean':>8} {'< 0.1 / 10deg':>18} {'< 0.2 / 20deg':>18} {'< 0.3 / 30deg':>18}")
    for m, keys in (("q1", ("0.1", "0.2", "0.3")), ("q2", ("0.1", "0.2", "0.3")), ("q3", ("10", "20", "30"))):
        s = rep[m]
        cells = "".join(f"{_count(rep, m, k):>19}" for k in keys)
        lines.append(f"{m:4} {s['min']:>8.4f} {s['mean']:>8.4f}{cells}")
    return "\n".join(lines)
