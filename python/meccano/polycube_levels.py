"""Labels that carry a depth level, for solids whose faces of one direction lie at two depths.

A plain labelling gives each direction one label, so each chart is one face plane. On a solid
whose +x side is a thick hub and a thin arm, the graph cut then makes either one chart (the
plane between them) or a step chart the fitted grid cannot hold. Here a direction whose nearly
flat triangles' depths split in two well-apart groups gets two labels, one per depth level: the
cut then pays for putting a triangle at the wrong depth,

    data term       (A_t / mean A) ((1 - n_t . d) + lambda min(1, |depth_t - level| / gap)),

and two levels of one direction cost as opposite labels where they touch, so the cut chooses
where the depth changes. The labels become directions again before the repairs
(``polycube_label.repair``): what the levels change is where the cut puts the chart borders.

All thresholds are fractions of the solid's diagonal or of a direction's flat area, so a moved,
scaled or turned copy gets the same levels.
"""
from __future__ import annotations

import numpy as np

from .polycube_label import DIRS

#: Two depth groups of one direction are levels when their area-weighted means are at least this
#: fraction of the diagonal apart ...
MIN_GAP = 0.06
#: ... and each holds at least this share of the direction's flat area.
MIN_SHARE = 0.1
#: A triangle is flat for a direction when n . d exceeds this (within 26 degrees).
FLAT_COS = 0.9
#: Fewer flat triangles than this: the direction keeps one label.
MIN_FLAT = 20


def depth_levels(v, f, n, area) -> list:
    """Per direction (0..5), None or its two depth levels (lo, hi), depth = centroid . d: the
    split of its flat triangles' sorted depths with the largest between-group variance (Otsu's
    rule, area-weighted), kept when the means are MIN_GAP of the diagonal apart and each group
    holds MIN_SHARE of the flat area."""
    diag = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    centre = v[f].mean(axis=1)
    out = []
    for d in DIRS:
        flat = (n @ d) > FLAT_COS
        if flat.sum() < MIN_FLAT:
            out.append(None)
            continue
        depth = centre[flat] @ d
        order = np.argsort(depth)
        x, a = depth[order], area[flat][order]
        w1 = np.cumsum(a)[:-1]
        total = a.sum()
        w2 = total - w1
        ax = np.cumsum(a * x)
        m1 = ax[:-1] / w1
        m2 = (ax[-1] - ax[:-1]) / w2
        j = int(np.argmax(w1 * w2 * (m2 - m1) ** 2))
        if m2[j] - m1[j] >= MIN_GAP * diag and min(w1[j], w2[j]) >= MIN_SHARE * total:
            out.append((float(m1[j]), float(m2[j])))
        else:
            out.append(None)
    return out


def level_terms(v, f, n, area, levels, weight: float):
    """The cut's terms over depth-level labels: (data #F by L, direction of each label #L). A
    direction without levels keeps one label and its plain data term."""
    centre = v[f].mean(axis=1)
    scale = area / area.mean()
    cols, dirs = [], []
    for k, d in enumerate(DIRS):
        plain = 1 - n @ d
        if levels[k] is None:
            cols.append(plain)
            dirs.append(k)
            continue
        depth = centre @ d
        gap = levels[k][1] - levels[k][0]
        for level in levels[k]:
            cols.append(plain + weight * np.minimum(np.abs(depth - level) / gap, 1.0))
            dirs.append(k)
    return scale[:, None] * np.stack(cols, axis=1), np.array(dirs, dtype=np.int64)

