"""The pictures are real PNGs with content, and the cross-section is geometrically right."""
import numpy as np

import meccano
from meccano import plots
from meccano.plots import _plane_sections
from meccano.testing import kuhn_grid

PNG = b"\x89PNG\r\n\x1a\n"


def _is_png(path):
    data = path.read_bytes()
    return data[:8] == PNG and len(data) > 5000


def _area(polys):
    return sum(0.5 * abs(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1))) for p in polys)


def test_cross_section_polygons_tile_the_cut(tmp_path):
    pts, tets = kuhn_grid(4)
    # The plane cuts the unit cube in a unit square: the section polygons tile it exactly,
    # also when the plane runs through mesh faces (level 0.5 is a grid plane).
    for level in (0.37, 0.5):
        polys, ids = _plane_sections(pts, tets, axis=2, level=level)
        assert abs(_area(polys) - 1.0) < 1e-12, level
    polys, ids = _plane_sections(pts, tets, axis=2, level=0.37)
    assert len(ids) == 6 * 16 and all(len(p) in (3, 4) for p in polys)
    q, _ = meccano.tet_quality(pts, tets)
    assert _is_png(plots.cross_section(tmp_path / "section.png", pts, tets, q[:, 0]))


def test_curves_minimums_and_boundary_pictures(tmp_path):
    pts, tets = kuhn_grid(3)
    q, _ = meccano.tet_quality(pts, tets)
    rep = meccano.quality_report(pts, tets)
    assert _is_png(plots.quality_curves(tmp_path / "curves.png", {"grid": q, "again": q}))
    assert _is_png(plots.minimum_qualities(tmp_path / "mins.png", {"grid": rep, "again": rep}))
    faces = meccano._core.tet_boundary_faces(tets)
    assert _is_png(plots.boundary_view(tmp_path / "boundary.png", pts, faces))
