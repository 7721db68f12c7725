"""The surface labelled by the six axis directions, for an automatic polycube (curved solids).

The labelling route of PolyCut / Evocube, written from their papers: the solid is turned so that
its normals are near the axes (an orientation search), each triangle gets one of the labels
+x, -x, +y, -y, +z, -z (0..5: axis = label // 2, side = +1 for even labels) by a graph cut
(alpha-expansion, each move one s-t min cut by the core's max-flow, ``param/min_cut.rs``), with

    data term       (A_t / mean A) (1 - n_t . d_label)
    smoothness      beta (edge length / mean length) between different labels on different axes,
                    K times that between opposite labels (K = 2: a metric; K = 1e4: a hard ban),

and the labelling is repaired (small charts merged, opposite labels parted by the hard cut,
ears moved to the neighbour chart). :func:`analyse` then reads the chart layout off the labels
(charts, their boundary loops, corners, arcs) and names the first defect that would stop a
polycube from being built on it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

DIRS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)


def normals_areas(v, f):
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    a = np.linalg.norm(n, axis=1)
    return n / np.maximum(a, 1e-300)[:, None], a / 2


def _rotations(vecs):
    from scipy.spatial.transform import Rotation
    return Rotation.from_rotvec(vecs).as_matrix()


def align_rotation(v, f, samples: int = 400, seed: int = 0):
    """A rotation R (3 by 3) that brings the normals near the axes: it minimises
    sum_t A_t (1 - max_i |(R n_t)_i|) over random rotations, the principal axes and the input
    orientation, refined by Nelder-Mead. The input orientation is kept unless R is better by 2 %.
    Returns (R, cost of R / area, cost of the identity / area)."""
    from scipy.optimize import minimize
    from scipy.spatial.transform import Rotation

    n, a = normals_areas(v, f)
    if len(n) > 4000:  # the search on an area-weighted sample; the cost is a smooth average
        pick = np.random.default_rng(seed).choice(len(n), 4000, replace=False, p=a / a.sum())
        n, a = n[pick], np.ones(4000)
    total = a.sum()

    def cost(mats):
        x = np.abs(np.matmul(n, mats.transpose(0, 2, 1)))  # (R n_t)_i for every turn and triangle
        m = np.maximum(np.maximum(x[..., 0], x[..., 1]), x[..., 2])
        return (1 - m) @ a / total

    c = v.mean(axis=0)
    _, _, vt = np.linalg.svd((v - c) * np.sqrt(np.bincount(f.ravel(), minlength=len(v)) + 1.0)[:, None],
                             full_matrices=False)
    pca = vt if np.linalg.det(vt) > 0 else vt * np.array([[1], [1], [-1]])
    cands = np.concatenate([np.eye(3)[None], pca[None], Rotation.random(samples, random_state=seed).as_matrix()])
    costs = np.concatenate([cost(cands[i:i + 50]) for i in range(0, len(cands), 50)])
    best, best_cost = np.eye(3), costs[0]
    for i in np.argsort(costs)[:2]:
        r0 = Rotation.from_matrix(cands[i]).as_rotvec()
        res = minimize(lambda x: cost(_rotations(x[None]))[0], r0, method="Nelder-Mead",
                       options=dict(xatol=1e-4, fatol=1e-7, maxiter=300))
        if res.fun < best_cost:
            best, best_cost = _rotations(res.x[None])[0], res.fun
    if best_cost > 0.98 * costs[0]:
        return np.eye(3), float(costs[0]), float(costs[0])
    return best, float(best_cost), float(costs[0])


@dataclass
class Adjacency:
    """Triangle pairs across each edge: pairs #E by 2 triangles, edges #E by 2 vertices, length;
    tri_edges (#F by 3, filled by :func:`triangle_edges`) the edge of each triangle's half-edges."""
    pairs: np.ndarray
    edges: np.ndarray
    length: np.ndarray
    tri_edges: np.ndarray | None = None


def adjacency(v, f) -> Adjacency:
    he = np.vstack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    tri = np.tile(np.arange(len(f)), 3)
    key = np.sort(he, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    k = key[order]
    same = (k[1:] == k[:-1]).all(axis=1)
    i = np.flatnonzero(same)
    pairs = np.stack([tri[order][i], tri[order][i + 1]], axis=1)
    edges = k[i]
    return Adjacency(pairs, edges, np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1))


#: The axis of each of the six direction labels.
AXES = (0, 0, 1, 1, 2, 2)


def _pair_cost(la, lb, w, opposite, axes=AXES):
    """Smoothness cost of labels la, lb across edges of weight w."""
    return w * _potts(float(opposite), tuple(axes))[la * len(axes) + lb]


@lru_cache(maxsize=16)
def _potts(opposite, axes=AXES):
    """The label-pair factor, flat (L * L, index la * L + lb): 0 for one label, 1 for labels on
    different axes, `opposite` for two labels on one axis (opposite directions, or one
    direction at two depths)."""
    axis = np.asarray(axes)
    table = np.where(axis[:, None] == axis[None, :], opposite, 1.0)
    np.fill_diagonal(table, 0.0)
    table.flags.writeable = False
    return table.ravel()


def energy(labels, data, adj, w, opposite, axes=AXES):
    return data[np.arange(len(labels)), labels].sum() + _pair_cost(labels[adj.pairs[:, 0]], labels[adj.pairs[:, 1]],
                                                                    w, opposite, axes).sum()


def _source_side(unary_s, unary_t, i, j, pw):
    """Whether each node is on the source side of the minimum s-t cut that the residual graph of
    a maximum flow reaches from s (the smallest source side, the same whatever flow is found):
    node k has capacity unary_s[k] from s and unary_t[k] to t, arc i -> j capacity pw (all
    integers >= 0). The core's Boykov-Kolmogorov max-flow (``param/min_cut.rs``): the rocker
    arm's 30 moves (20k triangles) took 0.20 s of CPU against OR-Tools' push-relabel's 0.76 s,
    with the same cuts."""
    from . import _core

    keep = pw > 0
    return _core.min_cut_source_side(unary_s, unary_t, i[keep], j[keep], pw[keep])


def _expand(labels, alpha, data, adj, w, opposite, scale, axes=AXES):
    """One alpha-expansion move by an s-t min cut (node in the source set keeps its label)."""
    nt = len(labels)
    i, j = adj.pairs[:, 0], adj.pairs[:, 1]
    li, lj = labels[i], labels[j]
    al = np.full_like(li, alpha)
    e00 = _pair_cost(li, lj, w, opposite, axes)
    e01 = _pair_cost(li, al, w, opposite, axes)
    e10 = _pair_cost(al, lj, w, opposite, axes)
    # E(xi, xj) = e00 + (e10 - e00) xi + (0 - e10) xj + (e01 + e10 - e00) (1 - xi) xj
    unary1 = data[:, alpha].copy()
    unary0 = data[np.arange(nt), labels].copy()
    lin = np.bincount(i, e10 - e00, nt) - np.bincount(j, e10, nt)
    pos = lin > 0
    unary1 += np.where(pos, lin, 0)
    unary0 += np.where(pos, 0, -lin)
    unary1[labels == alpha] = 1e9  # already alpha: keeping is the same move
    m = np.minimum(unary0, unary1)
    unary0 -= m
    unary1 -= m
    pw = np.maximum(e01 + e10 - e00, 0)
    def integer(c):
        return np.minimum(np.round(c * scale), 2**30).astype(np.int64)

    in_source = _source_side(integer(unary1), integer(unary0), i.astype(np.int64), j.astype(np.int64), integer(pw))
    new = labels.copy()
    new[~in_source] = alpha
    return new


def graph_cut(labels, data, adj, w, opposite, sweeps: int = 6, axes=AXES):
    """Alpha-expansion from `labels` over the labels of `axes` (one axis per label, the columns
    of data): sweeps over the labels until no sweep lowers the energy by 0.1 %."""
    scale = 1000.0 / max(np.median(w), 1e-12)
    e = energy(labels, data, adj, w, opposite, axes)
    for _ in range(sweeps):
        e_sweep = e
        for alpha in range(len(axes)):
            new = _expand(labels, alpha, data, adj, w, opposite, scale, axes)
            en = energy(new, data, adj, w, opposite, axes)
            if en < e - 1e-9 * abs(e):
                labels, e = new, en
        if e > e_sweep - 1e-3 * abs(e_sweep):  # a sweep that gains under 0.1 % ends the search
            break
    return labels


def charts_of(labels, adj, nt):
    same = labels[adj.pairs[:, 0]] == labels[adj.pairs[:, 1]]
    p = adj.pairs[same]
    g = sp.coo_matrix((np.ones(len(p)), (p[:, 0], p[:, 1])), shape=(nt, nt))
    return connected_components(g, directed=False)[1]


def merge_small(labels, adj, area, min_frac=0.002, min_tris=6):
    """Charts below min_frac of the area or min_tris triangles take the label of the neighbour
    chart with the longest shared border (one not opposite, when there is one)."""
    nt = len(labels)
    for _ in range(50):
        chart = charts_of(labels, adj, nt)
        k = chart.max() + 1
        ca = np.bincount(chart, area, k)
        cn = np.bincount(chart, minlength=k)
        small = (ca < min_frac * area.sum()) | (cn < min_tris)
        if not small.any():
            return labels
        c = int(np.argmin(np.where(small, ca, np.inf)))
        a, b = chart[adj.pairs[:, 0]], chart[adj.pairs[:, 1]]
        border = (a == c) ^ (b == c)
        other = np.where(a[border] == c, adj.pairs[border, 1], adj.pairs[border, 0])
        lab = labels[other]
        score = np.bincount(lab, adj.length[border], 6)
        own = labels[chart == c][0]
        score[own ^ 1] *= 1e-3
        labels = labels.copy()
        labels[chart == c] = int(np.argmax(score))
    return labels


def _half_edge_pairs(he, adj: Adjacency, nv: int):
    """The adjacency pair (edge index) of each half-edge he (#F by 3 by 2), by the sorted edge key."""
    ekey = adj.edges[:, 0].astype(np.int64) * nv + adj.edges[:, 1]
    by_key = np.argsort(ekey)
    hkey = np.minimum(he[..., 0], he[..., 1]).astype(np.int64) * nv + np.maximum(he[..., 0], he[..., 1])
    return by_key[np.searchsorted(ekey[by_key], hkey)]


def _half_edges(f):
    """Each triangle's half-edges (#F by 3 by 2): (v0, v1), (v1, v2), (v2, v0)."""
    return np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1)


def triangle_edges(adj: Adjacency, f):
    """The adjacency pair (edge index) of each triangle's half-edges (#F by 3), computed once per
    adjacency (the repairs and the layout analysis of every candidate read it)."""
    if adj.tri_edges is None:
        adj.tri_edges = _half_edge_pairs(_half_edges(f), adj, int(f.max()) + 1)
    return adj.tri_edges


def flip_ears(labels, f, adj, rounds=30):
    """A triangle with two edges on the border of one neighbouring chart would map to a zero-area
    triangle (its three vertices on one straight polycube edge): it joins that chart."""
    nt = len(labels)
    te = np.sort(triangle_edges(adj, f), axis=1)  # each triangle's 3 edges
    for _ in range(rounds):
        chart = charts_of(labels, adj, nt)
        other = np.where(adj.pairs[:, 0][te] == np.arange(nt)[:, None], adj.pairs[:, 1][te], adj.pairs[:, 0][te])
        oc = chart[other]
        mine = chart[:, None]
        changed = False
        new = labels.copy()
        for t in np.flatnonzero(((oc != mine).sum(axis=1) >= 2)):
            cs = oc[t][oc[t] != chart[t]]
            vals, cnt = np.unique(cs, return_counts=True)
            if cnt.max() >= 2:
                nb = other[t][oc[t] == vals[np.argmax(cnt)]][0]
                new[t] = labels[nb]
                changed = True
        labels = new
        if not changed:
            break
    return labels


def part_opposites(labels, data, adj, w, sweeps=6):
    """Where opposite labels touch: a 2-ring band around that border takes the best label on
    another axis, then the hard cut (opposite labels cost 1e4) keeps them apart."""
    a, b = labels[adj.pairs[:, 0]], labels[adj.pairs[:, 1]]
    opp = (a // 2 == b // 2) & (a != b)
    if not opp.any():
        return labels
    nt = len(labels)
    band = np.zeros(nt, bool)
    band[adj.pairs[opp].ravel()] = True
    for _ in range(2):
        touch = band[adj.pairs[:, 0]] | band[adj.pairs[:, 1]]
        band[adj.pairs[touch].ravel()] = True
    labels = labels.copy()
    for t in np.flatnonzero(band):
        d = data[t].copy()
        d[[2 * (labels[t] // 2), 2 * (labels[t] // 2) + 1]] = np.inf
        labels[t] = int(np.argmin(d))
    # the band may itself hold opposite neighbours; part those greedily, then the hard cut
    for _ in range(10):
        a, b = labels[adj.pairs[:, 0]], labels[adj.pairs[:, 1]]
        opp = (a // 2 == b // 2) & (a != b)
        if not opp.any():
            break
        for t in adj.pairs[opp, 1]:
            d = data[t].copy()
            d[[2 * (labels[t] // 2), 2 * (labels[t] // 2) + 1]] = np.inf
            labels[t] = int(np.argmin(d))
    return graph_cut(labels, data, adj, w, 1e4, sweeps)


def direction_data(n, area):
    """The six directions' data term, #F by 6: (A_t / mean A) (1 - n_t . d)."""
    return (area / area.mean())[:, None] * (1 - n @ DIRS.T)


def repair(labels, f, adj, area, data, w, hard_sweeps: int = 6):
    """Direction labels (0..5) repaired: small charts merged, opposite labels parted by the hard
    cut (at most `hard_sweeps` sweeps), small charts merged again, ears moved to the neighbour
    chart."""
    labels = merge_small(labels, adj, area)
    labels = part_opposites(labels, data, adj, w, hard_sweeps)
    labels = merge_small(labels, adj, area)
    return flip_ears(labels, f, adj)


def label(v, f, beta: float, adj: Adjacency | None = None, start=None, sweeps: int = 6, terms=None,
          hard_sweeps: int = 6):
    """Graph-cut labelling with smoothness weight beta, repaired. The cut starts from `start`
    (default: each triangle's nearest label) and runs at most `sweeps` sweeps. `terms` = (data
    #F by L, direction of each label) cuts over other labels than the six directions (depth
    levels, ``polycube_levels``); their directions are what is repaired, the hard cut with at
    most `hard_sweeps` sweeps. Returns (repaired direction labels #F (0..5), the cut's labels)."""
    adj = adjacency(v, f) if adj is None else adj
    n, area = normals_areas(v, f)
    data = direction_data(n, area)
    w = beta * adj.length / adj.length.mean()
    if terms is None:
        labels = np.argmax(n @ DIRS.T, axis=1) if start is None else start
        cut = graph_cut(labels, data, adj, w, 2.0, sweeps)
        directions = cut
    else:
        cut_data, dirs = terms
        labels = np.argmin(cut_data, axis=1) if start is None else start
        cut = graph_cut(labels, cut_data, adj, w, 2.0, sweeps, tuple(int(d) // 2 for d in dirs))
        directions = np.asarray(dirs)[cut]
    return repair(directions, f, adj, area, data, w, hard_sweeps), cut


class LayoutError(Exception):
    """A labelling from which no polycube can be built; the message says why."""


@dataclass
class Layout:
    """The chart layout a labelling gives.

    chart #F chart of each triangle; chart_label #C; corners: vertex -> (3 charts);
    loops[c]: list of (vertex cycle, corner positions in the cycle);
    arcs: list of (chart, other chart, vertex list from corner to corner)."""
    chart: np.ndarray
    chart_label: np.ndarray
    corners: dict
    loops: list
    arcs: list = field(default_factory=list)


def analyse(labels, f, adj: Adjacency, nv: int) -> Layout:
    """The chart layout of a labelling, or LayoutError naming the first defect: opposite charts
    touching, a vertex on more than 3 charts or on 3 charts not on 3 axes, a chart with a
    handle, a pinched chart, a chart border with no corner or fewer than 4."""
    nt = len(f)
    chart = charts_of(labels, adj, nt)
    k = chart.max() + 1
    clabel = np.zeros(k, np.int64)
    clabel[chart] = labels
    ca, cb = chart[adj.pairs[:, 0]], chart[adj.pairs[:, 1]]
    border = ca != cb
    la, lb = clabel[ca[border]], clabel[cb[border]]
    if ((la // 2) == (lb // 2)).any():
        e = adj.edges[border][np.flatnonzero((la // 2) == (lb // 2))[0]]
        raise LayoutError(f"charts of opposite directions touch (edge {e.tolist()})")
    # per vertex: border edges incident and distinct charts
    bv = adj.edges[border].ravel()
    nborder = np.bincount(bv, minlength=nv)
    # the distinct (vertex, chart) pairs, sorted by vertex then chart (one integer key each:
    # np.unique along axis 0 sorts rows as records, several times slower)
    key = np.unique(f.ravel().astype(np.int64) * k + np.repeat(chart, 3))
    vc = np.stack([key // k, key % k], axis=1)
    ncharts = np.bincount(vc[:, 0], minlength=nv)
    ok = ((nborder == 0) & (ncharts == 1)) | ((nborder == 2) & (ncharts == 2)) | ((nborder == 3) & (ncharts == 3))
    if not ok.all():
        x = int(np.flatnonzero(~ok)[0])
        raise LayoutError(f"vertex {x} lies on {ncharts[x]} charts with {nborder[x]} chart borders (a corner must join 3)")
    corners = {}
    start = np.searchsorted(vc[:, 0], np.arange(nv))
    for x in np.flatnonzero(ncharts == 3):
        cs = vc[start[x]:start[x] + 3, 1]
        if len(set(clabel[cs] // 2)) != 3:
            raise LayoutError(f"corner vertex {x} joins charts not on three axes")
        corners[int(x)] = tuple(int(c) for c in cs)
    # chart topology: Euler characteristic and boundary loops
    he = _half_edges(f)
    pair = triangle_edges(adj, f)
    p0, p1 = adj.pairs[pair, 0], adj.pairs[pair, 1]
    across = chart[np.where(p0 == np.arange(nt)[:, None], p1, p0)]
    ts, ks = np.nonzero(across != chart[:, None])  # border half-edges, by triangle, then edge
    nxt = [dict() for _ in range(k)]
    for c, a, b, o in zip(chart[ts].tolist(), he[ts, ks, 0].tolist(), he[ts, ks, 1].tolist(), across[ts, ks].tolist()):
        if a in nxt[c]:
            raise LayoutError(f"chart {c} is pinched at vertex {a}")
        nxt[c][a] = (b, o)
    loops = [[] for _ in range(k)]
    arcs = []
    cnt_f = np.bincount(chart, minlength=k)
    nv_of = np.bincount(vc[:, 1], minlength=k)  # vertices per chart
    for c in range(k):
        seen = set()
        for s in nxt[c]:
            if s in seen:
                continue
            cyc, x = [], s
            while x not in seen:
                seen.add(x)
                cyc.append(x)
                x = nxt[c][x][0]
            cpos = [i for i, x in enumerate(cyc) if x in corners]
            if not cpos:
                raise LayoutError(f"a border of chart {c} (direction {'+-'[clabel[c] % 2]}{'xyz'[clabel[c] // 2]}) has no corner")
            if len(cpos) < 4:
                raise LayoutError(f"a border of chart {c} has {len(cpos)} corners (a polycube face needs 4 or more)")
            loops[c].append((cyc, cpos))
            m = len(cyc)
            for i, p in enumerate(cpos):
                q = cpos[(i + 1) % len(cpos)]
                span = (q - p) % m or m
                verts = [cyc[(p + j) % m] for j in range(span + 1)]
                others = {nxt[c][x][1] for x in verts[:-1]}
                if len(others) != 1:
                    raise LayoutError(f"chart {c}: a border between two corners runs along {len(others)} charts")
                arcs.append((c, others.pop(), verts))
        # genus of the chart: chi = V - E + F = 2 - 2g - loops
        nv_c = nv_of[c]
        ne_c = (3 * cnt_f[c] + sum(len(cy) for cy, _ in loops[c])) // 2
        chi = nv_c - ne_c + cnt_f[c]
        if chi != 2 - len(loops[c]):
            raise LayoutError(f"chart {c} is not a disk with holes (Euler characteristic {chi}, {len(loops[c])} borders): a handle is left uncut")
    return Layout(chart, clabel, corners, loops, arcs)
