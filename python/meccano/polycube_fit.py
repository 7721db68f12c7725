"""From a chart layout (``polycube_label.analyse``) to a polycube and the per-vertex map onto it.

1. **Face positions.** Each chart is a face in the plane x_axis = p_c. An arc between charts A
   and B, from corner P to corner Q, is a polycube edge along the third axis k; its ends take
   their k coordinate from the k-chart at P and at Q, so p(C_Q) - p(C_P) has the sign of the
   surface's (Q - P)_k. Per axis these orderings form a difference graph, which must be acyclic;
   the positions are the least-squares fit, under them (SLSQP, at least 2 % of the diagonal
   apart), of the arcs' edges to the arcs' lengths on the surface and of the charts' planes to
   the mean coordinates under them.
2. **Grid.** The distinct positions per axis become grid planes; each interval gets
   round(width / h) unit cubes (h the thinnest interval, but at least the largest extent / 4),
   so that cubes stand for near-cubic cells. Corners are integer points.
3. **Embedding.** The cubes are the grid cells whose winding number with respect to the face
   polygons is 1, by rays along each of the three axes; every cell must have 0 or 1 and the
   three rays must agree (else the polycube overlaps itself).
4. **Map.** Corners go to their grid points, arcs onto their edges by arc length. Every
   non-convex or holed face is cut into rectangles (from each reflex corner, the
   shorter of the two cuts along the face's axes to the first border or earlier cut), each cut a shortest path through the chart's interior
   ending at a corner or at a pinned arc vertex; then one mean value (Floater) solve places every
   other vertex inside its rectangle, which is convex, so the map is one-to-one there.

Every failure is a ``LayoutError`` naming why; the map is then proven one-to-one by the exact
chart validation (``polycube_map_report``) by the caller.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from .polycube_label import Layout, LayoutError

#: The arc lengths' share in the face positions' fit (see face_positions): 0 fits the planes to
#: the charts' mean coordinates alone.
ARC_WEIGHT = 0.5


def _topo_ok(nodes, cons):
    """True if the difference constraints (lo, hi) have no cycle."""
    indeg = {x: 0 for x in nodes}
    out = {x: [] for x in nodes}
    for lo, hi in cons:
        out[lo].append(hi)
        indeg[hi] += 1
    stack = [x for x in nodes if indeg[x] == 0]
    seen = 0
    while stack:
        x = stack.pop()
        seen += 1
        for y in out[x]:
            indeg[y] -= 1
            if indeg[y] == 0:
                stack.append(y)
    return seen == len(nodes)


def face_positions(lay: Layout, v, f, area, arc_weight: float = None):
    """Per chart, the plane position along its axis (dict chart -> float). LayoutError when an arc
    forces a zero-length edge or the orderings are cyclic.

    Per axis the positions minimise, under the ordering constraints, the sum of two terms: each
    arc's polycube edge (the difference of the planes at its two ends) against the arc's length
    on the surface, weighted by that length (share ``arc_weight``), and each chart's plane
    against the mean coordinate of the surface under it, weighted by area (share
    1 - ``arc_weight``). The first gives the faces the sides, so the shapes and sizes, of their
    charts; the second fixes where the planes sit (and alone would put the faces of a solid that
    is round across an axis well inside it: a chart's mean lies inside its border)."""
    from scipy.optimize import minimize

    arc_weight = ARC_WEIGHT if arc_weight is None else arc_weight
    diag = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    delta = 0.02 * diag
    k = len(lay.chart_label)
    axis = lay.chart_label // 2
    cen = v[f].mean(axis=1)
    ca = np.bincount(lay.chart, area, k)
    target = np.array([np.bincount(lay.chart, area * cen[:, axis[c]], k)[c] / ca[c] for c in range(k)])
    cons = [set() for _ in range(3)]
    lengths = [[] for _ in range(3)]  # per axis: (lower chart, upper chart, the arc's length on the surface)
    for c, d, verts in lay.arcs:
        p, q = verts[0], verts[-1]
        ax = 3 - axis[c] - axis[d]
        cp = [x for x in lay.corners[p] if x not in (c, d)][0]
        cq = [x for x in lay.corners[q] if x not in (c, d)][0]
        if cp == cq:
            raise LayoutError(f"the border of charts {c} and {d} starts and ends on chart {cp}: a zero-length polycube edge")
        pair = (cp, cq) if v[q, ax] >= v[p, ax] else (cq, cp)
        cons[ax].add(pair)
        lengths[ax].append((*pair, float(_cumulative_length(v, verts)[-1])))
    pos = {}
    for ax in range(3):
        nodes = [c for c in range(k) if axis[c] == ax]
        if not _topo_ok(nodes, cons[ax]):
            raise LayoutError(f"the charts normal to {'xyz'[ax]} have no consistent order (a cycle of edge directions)")
        idx = {c: i for i, c in enumerate(nodes)}
        t = target[nodes]
        wt = (1 - arc_weight) * ca[nodes] / ca[nodes].sum()
        A = np.zeros((len(cons[ax]), len(nodes)))
        for r, (lo, hi) in enumerate(cons[ax]):
            A[r, idx[hi]], A[r, idx[lo]] = 1, -1
        D = np.zeros((len(lengths[ax]), len(nodes)))  # D x: the arcs' polycube edges
        for r, (lo, hi, _) in enumerate(lengths[ax]):
            D[r, idx[hi]], D[r, idx[lo]] = 1, -1
        ell = np.array([x[2] for x in lengths[ax]])
        wa = arc_weight * ell / ell.sum() if len(ell) else ell
        x0 = t.copy()
        # a feasible start: longest path from the targets' minimum
        for _ in range(len(nodes)):
            for lo, hi in cons[ax]:
                x0[idx[hi]] = max(x0[idx[hi]], x0[idx[lo]] + delta)
        if len(cons[ax]):
            def energy(x):
                return ((wt * (x - t) ** 2).sum() + (wa * (D @ x - ell) ** 2).sum()) / delta**2

            def gradient(x):
                return 2 * (wt * (x - t) + D.T @ (wa * (D @ x - ell))) / delta**2
            res = minimize(energy, x0, jac=gradient, method="SLSQP",
                           constraints=[dict(type="ineq", fun=lambda x: (A @ x - delta) / delta, jac=lambda x: A / delta)],
                           options=dict(maxiter=200, ftol=1e-12))
            x = res.x if res.success and (A @ res.x >= 0.999 * delta).all() else x0
        else:
            x = x0
        for c in nodes:
            pos[c] = float(x[idx[c]])
    return pos, delta


def grid(lay: Layout, pos, delta, max_cubes_along: int = 4):
    """Integer plane coordinates per chart: (dict chart -> int, number of cells per axis)."""
    axis = lay.chart_label // 2
    out, size = {}, []
    planes = []
    for ax in range(3):
        cs = sorted((pos[c], c) for c in pos if axis[c] == ax)
        vals = []
        for p, _ in cs:
            if not vals or p - vals[-1] > delta / 2:
                vals.append(p)
        planes.append(np.array(vals))
    ext = max(p[-1] - p[0] for p in planes if len(p) > 1)
    widths = [np.diff(p) for p in planes]
    h = max(min(w.min() for w in widths if len(w)), ext / max_cubes_along)
    for ax in range(3):
        cnt = np.maximum(1, np.round(widths[ax] / h)).astype(np.int64)
        st = np.r_[0, np.cumsum(cnt)]
        size.append(int(st[-1]))
        for c in pos:
            if axis[c] == ax:
                out[c] = int(st[np.abs(planes[ax] - pos[c]).argmin()])
    return out, size


def corner_points(lay: Layout, plane):
    axis = lay.chart_label // 2
    pts = {}
    for x, cs in lay.corners.items():
        p = np.zeros(3)
        for c in cs:
            p[axis[c]] = plane[c]
        pts[x] = p
    return pts


def _frame(label):
    a = label // 2
    return (a + 1) % 3, (a + 2) % 3, 1 if label % 2 == 0 else -1


def face_polygons(lay: Layout, cpts):
    """Per chart, its loops as 2D integer polygons in the chart's (u, v) frame."""
    polys = []
    for c, loops in enumerate(lay.loops):
        u, w, _ = _frame(lay.chart_label[c])
        ps = []
        for cyc, cpos in loops:
            poly = np.array([[cpts[cyc[i]][u], cpts[cyc[i]][w]] for i in cpos])
            d = np.roll(poly, -1, axis=0) - poly
            if (np.abs(d).sum(axis=1) == 0).any():
                raise LayoutError(f"chart {c}: two corners of a face meet at one point (a zero-length edge)")
            if ((d[:, 0] != 0) & (d[:, 1] != 0)).any():
                raise LayoutError(f"chart {c}: a face edge is not along an axis")
            ps.append(poly)
        polys.append(ps)
    return polys


def _inside(polys, pts):
    """Even-odd point-in-region test of pts (#P by 2, never on an edge) against loops."""
    ins = np.zeros(len(pts), bool)
    for poly in polys:
        a, b = poly, np.roll(poly, -1, axis=0)
        for (x0, y0), (x1, y1) in zip(a, b):
            if y0 == y1:
                continue
            lo, hi = min(y0, y1), max(y0, y1)
            cross = (pts[:, 1] > lo) & (pts[:, 1] < hi) & (pts[:, 0] < x0)  # vertical edge at x0 (= x1)
            ins ^= cross
    return ins


def cubes_of(lay: Layout, plane, polys, size):
    """The grid cells the faces enclose once. LayoutError when the faces overlap themselves."""
    g = np.stack(np.meshgrid(*[np.arange(s) + 0.5 for s in size], indexing="ij"), axis=-1).reshape(-1, 3)
    winds = []
    for ray in range(3):
        w = np.zeros(len(g))
        for c, loops in enumerate(polys):
            lab = lay.chart_label[c]
            if lab // 2 != ray:
                continue
            u, vv, sgn = _frame(lab)
            hit = (g[:, ray] < plane[c]) & _inside(loops, g[:, [u, vv]])
            w += sgn * hit
        winds.append(w)
    for w in winds:
        if not np.isin(w, (0, 1)).all() or not (w == winds[0]).all():
            bad = int(np.flatnonzero(~np.isin(w, (0, 1)) | (w != winds[0]))[0])
            raise LayoutError(f"the polycube's faces overlap themselves (grid cell {g[bad] - 0.5} is enclosed "
                              f"{int(w[bad])} times)")
    return (g[winds[0] == 1] - 0.5).astype(np.int64)


#: The slope by which a rectangle cut leaves the grid direction (see vertex_map).
TILT = 0.2


def _mean_value_matrix(v, f):
    """Mean value weights w_ij (sparse, #V by #V) of every triangle corner."""
    rows, cols, vals = [], [], []
    for k in range(3):
        i, j, l = f[:, k], f[:, (k + 1) % 3], f[:, (k + 2) % 3]
        a, b = v[j] - v[i], v[l] - v[i]
        la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        cos = np.clip((a * b).sum(axis=1) / np.maximum(la * lb, 1e-300), -1, 1)
        th = np.tan(np.arccos(cos) / 2)
        rows += [i, i]
        cols += [j, l]
        vals += [th / np.maximum(la, 1e-300), th / np.maximum(lb, 1e-300)]
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(len(v), len(v)))


def _cumulative_length(v, verts):
    """Length along the path of vertices `verts` at each of them, from 0."""
    return np.r_[0, np.cumsum(np.linalg.norm(np.diff(v[verts], axis=0), axis=1))]


def _arc_length(v, verts):
    s = _cumulative_length(v, verts)
    return s / s[-1]


def _place(v, q, path, knots):
    """Vertices of a path onto straight pieces between its knots (path index -> point), by arc length."""
    s = _cumulative_length(v, path)
    ks = sorted(knots)
    ends = knots[ks[-1]] - knots[ks[0]]
    for j0, j1 in zip(ks, ks[1:]):
        p0, p1 = knots[j0], knots[j1]
        if np.dot(p1 - p0, ends) <= 0:
            raise LayoutError("two cuts end on one arc or cut in the wrong order")
        for j in range(j0, j1 + 1):
            q[path[j]] = p0 + (s[j] - s[j0]) / (s[j1] - s[j0]) * (p1 - p0)


def vertex_map(lay: Layout, v, f, plane, cpts, polys, keep_off: bool = False):
    """The per-vertex map onto the polycube's boundary (#V by 3), or LayoutError."""
    nv = len(v)
    q = np.full((nv, 3), np.nan)
    fixed = np.zeros(nv, bool)
    on_border = np.zeros(nv, bool)
    for c, loops in enumerate(lay.loops):
        for cyc, _ in loops:
            on_border[cyc] = True
    for x, p in cpts.items():
        q[x], fixed[x] = p, True
    # the arc of each face edge: (chart, loop, edge) -> vertex list
    arc_of = {}
    for c, loops in enumerate(lay.loops):
        for li, (cyc, cpos) in enumerate(loops):
            m = len(cyc)
            for e, p in enumerate(cpos):
                r = cpos[(e + 1) % len(cpos)]
                span = (r - p) % m or m
                arc_of[(c, li, e)] = [cyc[(p + j) % m] for j in range(span + 1)]
    pins = {}  # arc vertex -> 3D point where a cut ends on it
    cuts = []  # [path, {path index: 3D point}] per cut, knots at both ends and where cuts end on it
    used = on_border.copy()
    adj_edges = np.vstack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    el = np.linalg.norm(v[adj_edges[:, 0]] - v[adj_edges[:, 1]], axis=1)
    tri_chart = np.repeat(lay.chart[None], 3, axis=0).ravel()
    # With keep_off, cut paths keep away from the borders (a cut hugging a border can leave no
    # room for the next cut): edges within 3 rings of a border cost up to 4 times their length.
    ring = np.where(on_border, 0, 99)
    for r in range(1, 4):
        nb = ring[adj_edges[:, 0]] == r - 1
        ring[adj_edges[nb, 1]] = np.minimum(ring[adj_edges[nb, 1]], r)
    if keep_off:
        el = el * (1 + np.maximum(0, 3 - np.minimum(ring[adj_edges[:, 0]], ring[adj_edges[:, 1]])))
    for c, loops in enumerate(polys):
        lab = lay.chart_label[c]
        u, w, sgn = _frame(lab)
        edges2d = []
        for li, poly in enumerate(loops):
            for e in range(len(poly)):
                edges2d.append((poly[e].astype(np.float64), poly[(e + 1) % len(poly)].astype(np.float64), ("arc", li, e)))
        inchart = tri_chart == c
        ce, cl = adj_edges[inchart], el[inchart]

        def to3(pt):
            h3 = np.zeros(3)
            h3[lab // 2], h3[u], h3[w] = plane[c], pt[0], pt[1]
            return h3
        for li, poly in enumerate(loops):
            cyc, cpos = lay.loops[c][li]
            n = len(poly)
            for i in range(n):
                p = poly[i].astype(np.float64)
                din, dout = p - poly[i - 1], poly[(i + 1) % n] - p
                turn = sgn * (din[0] * dout[1] - din[1] * dout[0])
                if turn >= 0:
                    continue  # convex corner
                # The cut extends one of the two border edges through the corner, turned by
                # atan(TILT) away from the other border edge: both angles it leaves at the
                # corner are then below 180 degrees, so the triangle between the cut's first
                # step and the collinear border edge is never flat, and every piece is convex.
                # It ends at the first border or earlier cut of the chart.
                def ray(k):
                    """The cut along the frame's axis k through the corner, tilted, and where it
                    first meets a border or an earlier cut: (distance, hit, direction, other)."""
                    if din[1 - k] == 0:
                        d, e_other = np.sign(din), np.sign(dout)
                    else:
                        d, e_other = -np.sign(dout), -np.sign(din)
                    d = d.astype(np.float64) - TILT * e_other
                    best, hit = np.inf, None
                    for a, b, what in edges2d:
                        m = np.array([d, a - b]).T
                        det = np.linalg.det(m)
                        if abs(det) < 1e-12:
                            continue
                        t, r = np.linalg.solve(m, a - p)
                        if 1e-9 < t < best and -1e-12 <= r <= 1 + 1e-12:
                            best, hit = t, (a, b, what, r)
                    return best, hit, d, e_other
                # Of the two cuts (along either axis) the shorter: it leaves the less slender
                # pieces (double torus min q1 0.417 -> 0.529 against always cutting along u).
                best, hit, d, e_other = min((ray(0), ray(1)), key=lambda x: x[0])
                if hit is None:
                    raise LayoutError(f"chart {c}: a cut from a reflex corner finds no border")
                a, b, what, r = hit
                hpt = p + best * d
                start = cyc[cpos[i]]
                # The cut ends on the segment the ray meets, at the vertex there nearest to the
                # corner on the surface among those that keep it turned by 5 to 45 degrees from
                # the grid direction d0 (so both angles stay below 180 degrees): a cut that follows
                # the surface's own shortest path distorts least.
                if what[0] == "arc":
                    line = arc_of[(c, what[1], what[2])]
                    taken = [x in pins for x in line]
                else:
                    line, knots = cuts[what[1]]
                    taken = [j in knots for j in range(len(line))]
                sl = _arc_length(v, line)
                d0, eo = d + TILT * e_other, e_other
                pts2 = a[None] + sl[:, None] * (b - a)[None]
                along, across = (pts2 - p) @ d0, -(pts2 - p) @ eo
                with np.errstate(divide="ignore", invalid="ignore"):
                    slope = across / along
                valid = (along > 0) & (slope >= np.tan(np.radians(5))) & (slope <= 1.0) & ~np.array(taken)
                valid[[0, -1]] = False
                cand = [line[j] for j in np.flatnonzero(valid)]
                free_e = ~used[ce[:, 0]] & ~used[ce[:, 1]]
                from_start = (ce[:, 0] == start) & ~used[ce[:, 1]]
                into = np.isin(ce[:, 1], cand) & (~used[ce[:, 0]] | (ce[:, 0] == start))
                rows = np.r_[ce[free_e, 0], ce[free_e, 1], ce[from_start, 0], ce[from_start, 1], ce[into, 0], ce[into, 1]]
                cols = np.r_[ce[free_e, 1], ce[free_e, 0], ce[from_start, 1], ce[from_start, 0], ce[into, 1], ce[into, 0]]
                lens = np.r_[cl[free_e], cl[free_e], cl[from_start], cl[from_start], cl[into], cl[into]]
                # edges out of start or into an end only: neither is passed through
                keep = (cols != start) & ~np.isin(rows, cand)
                g = sp.csr_matrix((lens[keep], (rows[keep], cols[keep])), shape=(nv, nv))
                dist, pred = dijkstra(g, directed=True, indices=start, return_predecessors=True)
                reach = [x for x in cand if np.isfinite(dist[x])]
                if not reach:
                    raise LayoutError(f"chart {c}: no path through the chart for a cut from corner vertex {start}")
                end = min(reach, key=lambda x: dist[x])
                j = line.index(end)
                hpt = pts2[j]
                if what[0] == "arc":
                    pins[end] = to3(hpt)
                else:
                    knots[j] = to3(hpt)
                path = [end]
                while path[-1] != start:
                    path.append(int(pred[path[-1]]))
                path = path[::-1]
                used[path] = True
                cuts.append([path, {0: to3(p), len(path) - 1: to3(hpt)}])
                edges2d.append((p, hpt, ("cut", len(cuts) - 1)))
    # arcs, then cuts, by arc length between their knots (corners, pins, cut ends)
    for (c, li, e), arc in arc_of.items():
        knots = {j: (q[x] if j in (0, len(arc) - 1) else pins[x]) for j, x in enumerate(arc)
                 if j in (0, len(arc) - 1) or x in pins}
        _place(v, q, arc, knots)
        fixed[arc] = True
    for path, knots in cuts:
        _place(v, q, path, knots)
        fixed[path] = True
    # mean value solve for the rest
    W = _mean_value_matrix(v, f)
    freei = np.flatnonzero(~fixed)
    if len(freei):
        Wff = W[freei][:, freei]
        Wfx = W[freei][:, np.flatnonzero(fixed)]
        deg = np.asarray(W[freei].sum(axis=1)).ravel()
        L = sp.diags(deg) - Wff
        rhs = Wfx @ q[fixed]
        from scipy.sparse.linalg import splu
        lu = splu(L.tocsc())
        q[freei] = lu.solve(rhs)
        # a free vertex lies inside one chart: its plane coordinate exactly the chart's
        tri = np.repeat(np.arange(len(f)), 3)
        chart_of = np.empty(nv, np.int64)
        chart_of[f.ravel()] = lay.chart[tri]
        c = chart_of[freei]
        q[freei, lay.chart_label[c] // 2] = [plane[x] for x in c]
    return q
