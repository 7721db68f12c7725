"""Outputs of a heat run: ``report.json`` (options and one entry per accepted step),
``heat.pvd`` with one VTU per saved step (point data u, cell data q1 and level), and the
paper's pictures (Figs. 6-9) plus tetrahedra and nodes against time. Every file is written
atomically."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..io import atomic_output

STEP_KEYS = ("t", "tau", "nodes", "tets", "eta_space", "eta_time", "eta_coarsen", "min_q1", "mean_q1", "pct_q1_below_0.1",
             "pct_q1_below_0.2", "pct_q1_below_0.3", "cg_iterations", "assemble_s", "solve_s", "estimate_s", "adapt_s")
ERROR_KEYS = ("error_l2", "error_h1", "error_l2_interval")


def _json_ready(x):
    if isinstance(x, dict):
        return {k: _json_ready(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_ready(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


def write_json(path, data):
    def w(tmp):
        with open(tmp, "w") as f:
            json.dump(_json_ready(data), f, indent=1)
            f.write("\n")

    atomic_output(path, w)


class Snapshots:
    """Collects the saved steps: writes their VTU files and keeps what the pictures need."""

    def __init__(self, out_dir: Path, frame, picture_times=()):
        self.dir = Path(out_dir)
        self.frame = frame
        self.entries = []      # (t, file name)
        self.q1 = {}           # t -> q1 array (Fig. 9)
        self.fields = {}       # t -> (points, tets, u) (Fig. 7)
        self.picture_times = tuple(picture_times)

    def __call__(self, t, points, tets, u, q1, level, tag):
        import meshio

        name = f"heat_{len(self.entries):04d}.vtu"
        phys = self.frame.to_physical(points)
        m = meshio.Mesh(phys, [("tetra", np.asarray(tets))], point_data={"u": np.asarray(u, dtype=np.float64)},
                        cell_data={"q1": [np.asarray(q1, dtype=np.float64)],
                                   "level": [np.asarray(level, dtype=np.int32)]})
        atomic_output(self.dir / name, lambda tmp: meshio.write(tmp, m, file_format="vtu"))
        self.entries.append((float(t), name))
        self.q1[round(float(t), 9)] = np.asarray(q1).copy()
        if any(abs(t - s) < 1e-9 for s in self.picture_times):
            self.fields[round(float(t), 9)] = (np.asarray(points).copy(), np.asarray(tets).copy(), np.asarray(u).copy())
        self.write_pvd()

    def write_pvd(self):
        rows = "\n".join(f'    <DataSet timestep="{t:.9g}" group="" part="0" file="{n}"/>' for t, n in self.entries)
        text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
                f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n")
        atomic_output(self.dir / "heat.pvd", lambda tmp: Path(tmp).write_text(text))


def _save(fig, path):
    atomic_output(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))


def plane_cut(points, tets, u, axis: int, value: float):
    """Polygons (list of k by 2 arrays, k = 3 or 4) where the plane x_axis = value cuts the
    tetrahedra, and u interpolated at their centres."""
    p, t = np.asarray(points), np.asarray(tets)
    s = p[:, axis] - value
    s[s == 0] = 1e-12  # a node on the plane counts as above it, so faces in the plane still cut
    st = s[t]
    cut = (st.min(axis=1) < 0) & (st.max(axis=1) > 0)
    keep = [i for i in range(3) if i != axis]
    polys, vals = [], []
    edges = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    for e in np.flatnonzero(cut):
        v = t[e]
        pts, us = [], []
        for a, b in edges:
            sa, sb = s[v[a]], s[v[b]]
            if (sa < 0) != (sb < 0) and sa != sb:
                w = sa / (sa - sb)
                pts.append(p[v[a]] + w * (p[v[b]] - p[v[a]]))
                us.append(u[v[a]] + w * (u[v[b]] - u[v[a]]))
        q = np.asarray(pts)[:, keep]
        c = q.mean(axis=0)
        order = np.argsort(np.arctan2(q[:, 1] - c[1], q[:, 0] - c[0]))
        polys.append(q[order])
        vals.append(float(np.mean(us)))
    return polys, np.asarray(vals)


def pictures(out_dir, steps, snapshots: Snapshots, initial_quality: dict, cut_axis: int, cut_value: float,
             q1_times=(0.0, 0.5, 1.0, 1.5, 4.0), cut_times=(0.5, 1.0, 1.5)):
    """Write fig6_quality.png, fig8_low_quality.png, fig9_q1_curves.png, fig7_cuts.png and
    mesh_size.png into out_dir (the paper's Figs. 6-9 and tetrahedra/nodes against time)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    out = Path(out_dir)
    t = np.array([0.0] + [s["t"] for s in steps])
    col = lambda k: np.array([initial_quality[k]] + [s[k] for s in steps])

    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.plot(t, col("min_q1"), label="min q1")
    ax.plot(t, col("mean_q1"), label="mean q1")
    ax.set_xlabel("t"), ax.set_ylabel("q1"), ax.set_ylim(0, 1), ax.legend(), ax.grid(alpha=0.3)
    ax.set_title("Mesh quality over the run (paper Fig. 6)")
    fig.tight_layout()
    _save(fig, out / "fig6_quality.png")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for thr in ("0.1", "0.2", "0.3"):
        ax.plot(t, col(f"pct_q1_below_{thr}"), label=f"q1 < {thr}")
    ax.set_xlabel("t"), ax.set_ylabel("% of tetrahedra"), ax.legend(), ax.grid(alpha=0.3)
    ax.set_title("Low-quality tetrahedra over the run (paper Fig. 8)")
    fig.tight_layout()
    _save(fig, out / "fig8_low_quality.png")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for tq in q1_times:
        key = min(snapshots.q1, key=lambda k: abs(k - tq)) if snapshots.q1 else None
        if key is None or abs(key - tq) > 1e-6:
            continue
        q = np.sort(snapshots.q1[key])
        ax.plot(q, np.arange(1, len(q) + 1) / len(q), label=f"t = {key:g} ({len(q)} tets)")
    ax.set_xlabel("q1"), ax.set_ylabel("fraction of tetrahedra with quality <= q1"), ax.set_xlim(0, 1)
    ax.legend(), ax.grid(alpha=0.3), ax.set_title("Cumulative q1 (paper Fig. 9)")
    fig.tight_layout()
    _save(fig, out / "fig9_q1_curves.png")
    plt.close(fig)

    have = [tc for tc in cut_times if round(tc, 9) in snapshots.fields]
    if have:
        fig, axes = plt.subplots(1, len(have), figsize=(4.2 * len(have), 4.0), squeeze=False)
        umax = max(float(np.abs(snapshots.fields[round(tc, 9)][2]).max()) for tc in have) or 1.0
        for ax, tc in zip(axes[0], have):
            pts, tets, u = snapshots.fields[round(tc, 9)]
            polys, vals = plane_cut(pts, tets, u, cut_axis, cut_value)
            pc = PolyCollection(polys, array=vals, cmap="inferno", edgecolors="0.5", linewidths=0.15)
            pc.set_clim(0, umax)
            ax.add_collection(pc)
            ax.autoscale_view()
            ax.set_aspect("equal")
            ax.set_title(f"t = {tc:g}: {len(tets)} tets")
            ax.set_xticks([]), ax.set_yticks([])
        fig.colorbar(pc, ax=list(axes[0]), shrink=0.8, label="u")
        fig.suptitle(f"Cut x{cut_axis} = {cut_value:.3g} (normalised frame), coloured by u (paper Fig. 7)")
        _save(fig, out / "fig7_cuts.png")
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.plot(t, col("tets"), label="tetrahedra")
    ax.plot(t, col("nodes"), label="nodes")
    ax.set_xlabel("t"), ax.set_ylabel("count"), ax.legend(), ax.grid(alpha=0.3)
    ax.set_title("Mesh size over the run")
    fig.tight_layout()
    _save(fig, out / "mesh_size.png")
    plt.close(fig)
