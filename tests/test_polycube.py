"""Polycube meccanos: the file, its named errors, and meshes of genus > 0 solids on them."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import meshio
import numpy as np
import pytest

import meccano
from meccano.testing import (TOROID, axis_aligned_plate, holed_plate_cubes, knot_determinant, knot_tube_cubes, lattice_trefoil,
                             smoothed_polycube, toroid_torus)
from meccano.polycube import (Polycube, PolycubeCavityError, PolycubeEdgeContactError, PolycubeFileError,
                              PolycubeGenusError, PolycubeMapError, PolycubeNotConnectedError,
                              PolycubeVertexContactError, read_polycube, write_polycube)



def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "meccano", *map(str, args)], capture_output=True, text=True,
                          env=dict(os.environ), timeout=300)


@pytest.mark.parametrize("cubes, cls", [
    ([[0, 0, 0], [2, 0, 0]], PolycubeNotConnectedError),
    ([[0, 0, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [1, 1, 0]], PolycubeEdgeContactError),
    ([[0, 0, 0], [0, 0, -1], [1, 0, -1], [2, 0, -1], [2, 1, -1], [2, 1, 0], [2, 1, 1], [1, 1, 1]],
     PolycubeVertexContactError),
    ([[x, y, z] for x in range(3) for y in range(3) for z in range(3) if (x, y, z) != (1, 1, 1)], PolycubeCavityError),
])
def test_bad_polycubes_get_named_errors(cubes, cls):
    with pytest.raises(cls) as e:
        Polycube(np.array(cubes)).summary()
    assert isinstance(e.value, meccano.MeccanoError)
    assert e.value.kind.replace("_", "") in type(e.value).__name__.lower()
    assert "polycube" in str(e.value)


def test_toroid_summary_matches_the_papers_meccano():
    s = Polycube(TOROID).summary()
    assert (s["genus"], s["charts"], s["corners"], s["arcs"], s["holed_charts"]) == (1, 10, 16, 24, 2)


def test_polycube_file_round_trip_and_format_errors(tmp_path):
    v, f, q = toroid_torus(2)
    p = tmp_path / "p.json"
    write_polycube(p, Polycube(TOROID, edge=0.5, vertex_map=q))
    pc = read_polycube(p)
    assert (pc.cubes == TOROID).all() and pc.edge == 0.5 and np.allclose(pc.vertex_map, q)
    for text, what in [("[1, 2]", "JSON object"), ('{"cubes": [[0, 0]]}', "triples"),
                       ('{"cubes": [[0, 0, 0.5]]}', "integers"), ('{"cubes": [[0, 0, 0]], "edge": -1}', "positive"),
                       ('{"cubes": [[0, 0, 0]], "color": 1}', "unknown"), ("{", "not JSON")]:
        p.write_text(text)
        with pytest.raises(PolycubeFileError, match=what):
            read_polycube(p)


def test_torus_on_the_papers_toroid_meshes_valid_with_polycube_coordinates():
    v, f, q = toroid_torus(4)
    res = meccano.mesh(v, f, polycube=Polycube(TOROID, vertex_map=q), min_level=3)
    _, inverted = meccano.tet_quality(res.points, res.tets)
    assert not inverted.any()
    pcs = res.report["polycube"]
    assert (pcs["genus"], pcs["charts"], pcs["corners"]) == (1, 10, 16)
    # Boundary nodes' parametric coordinates lie on the toroid's boundary (polycube frame).
    o, e = np.array(pcs["origin"]), pcs["edge"]
    qb = (res.parametric[res.boundary] - o) / e
    on_plane = np.isclose(qb, np.round(qb), atol=1e-9)
    assert on_plane.any(axis=1).all()
    assert (qb > -1e-9).all() and (qb < 3 + 1e-9).all() and (qb[:, 2] < 1 + 1e-9).all()
    # Not in the hole: no boundary node strictly inside the centre cube.
    inside_hole = ((qb[:, :2] > 1 + 1e-9) & (qb[:, :2] < 2 - 1e-9)).all(axis=1)
    assert not inside_hole.any()
    assert res.report["hausdorff_rel"] < 0.01


def test_bad_maps_and_genus_get_named_errors():
    v, f, q = toroid_torus(3)
    with pytest.raises(PolycubeGenusError):
        meccano.mesh(v, f, polycube=Polycube(np.array([[0, 0, 0]]), vertex_map=q))
    swapped = q.copy()
    top = np.flatnonzero((q[:, 2] == 1) & (q[:, 0] % 1 != 0) & (q[:, 1] % 1 != 0))
    swapped[[top[0], top[3]]] = swapped[[top[3], top[0]]]
    with pytest.raises(PolycubeMapError, match="not covered once|across charts"):
        meccano.mesh(v, f, polycube=Polycube(TOROID, vertex_map=swapped))
    with pytest.raises(PolycubeMapError, match="no map"):
        meccano.mesh(v, f, polycube=Polycube(TOROID))


def test_cli_meshes_a_torus_with_a_polycube_file_and_reports_it(tmp_path):
    v, f, q = toroid_torus(4)
    src, pj, out, rep = tmp_path / "torus.obj", tmp_path / "p.json", tmp_path / "t.vtu", tmp_path / "r.json"
    meshio.write(src, meshio.Mesh(v, [("triangle", f)]))
    write_polycube(pj, Polycube(TOROID, vertex_map=q))
    r = run_cli("mesh", src, "--polycube", pj, "-o", out, "--report", rep, "--quiet", "--min-level", "3")
    assert r.returncode == 0, r.stderr
    assert "polycube: 8 cubes, genus 1" in r.stdout
    assert json.loads(rep.read_text())["polycube"]["genus"] == 1
    m = meshio.read(out)
    assert m.point_data["parametric"].shape == (len(m.points), 3)
    bad = tmp_path / "bad.json"
    bad.write_text('{"cubes": [[0, 0, 0], [2, 0, 0]]}')
    r = run_cli("mesh", src, "--polycube", bad, "-o", tmp_path / "x.vtu", "--quiet")
    assert r.returncode == 2 and "not face-connected" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x.vtu").exists()


@pytest.mark.parametrize("cubes, genus", [
    (np.array([[x, y, 0] for x in range(5) for y in range(3) if (x, y) not in ((1, 1), (3, 1))]), 2),
    (holed_plate_cubes(3), 3),
])
def test_curved_solids_of_genus_two_and_three_mesh_valid_on_their_polycubes(cubes, genus):
    v, f, q = smoothed_polycube(cubes, n=3, iterations=20, scale=10.0)
    surf = meccano.check_surface(v, f, strict=False)
    assert surf.report["genus"] == genus and surf.valid
    res = meccano.mesh(v, f, polycube=Polycube(cubes, vertex_map=q), min_level=3)
    _, inverted = meccano.tet_quality(res.points, res.tets)
    assert not inverted.any() and res.report["polycube"]["genus"] == genus
    assert res.report["hausdorff_rel"] < 0.01


def test_a_tube_along_a_trefoil_meshes_valid_on_its_polycube():
    path = lattice_trefoil(1.2)
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    assert knot_determinant(np.c_[np.cos(t), np.sin(t), 0 * t]) == 1
    assert knot_determinant(path) == 3  # a trefoil, not an unknotted ring
    cubes = knot_tube_cubes(path)
    v, f, q = smoothed_polycube(cubes, n=2, iterations=20, scale=5.0)
    rep = meccano.check_surface(v, f).report  # valid: in particular, the tube does not touch itself
    assert rep["genus"] == 1
    res = meccano.mesh(v, f, polycube=Polycube(cubes, vertex_map=q), min_level=0)
    _, inverted = meccano.tet_quality(res.points, res.tets)
    assert not inverted.any() and res.report["polycube"]["cubes"] == len(cubes)
    assert res.report["hausdorff_rel"] < 0.01


def test_cli_param_validates_a_polycube_map_and_draws_its_charts(tmp_path):
    v, f, q = toroid_torus(3)
    src, pj, png = tmp_path / "torus.obj", tmp_path / "p.json", tmp_path / "charts.png"
    meshio.write(src, meshio.Mesh(v, [("triangle", f)]))
    write_polycube(pj, Polycube(TOROID, vertex_map=q))
    r = run_cli("param", src, "--polycube", pj, "--png", png, "--json")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    assert rep["bijective"] and rep["polycube"]["charts"] == 10 and len(rep["checks"]) == 10
    assert png.stat().st_size > 20_000
    mirrored = q.copy()
    mirrored[:, 0] = 3 - mirrored[:, 0]  # orientation reversed: every chart folds
    write_polycube(pj, Polycube(TOROID, vertex_map=mirrored))
    r = run_cli("param", src, "--polycube", pj)
    assert r.returncode == 2 and "not covered once" in r.stderr


@pytest.mark.parametrize("holes", [2, 3])
def test_automatic_polycube_for_axis_aligned_plates_meshes_valid(holes, tmp_path):
    from meccano.polycube import build_polycube

    v, f, _ = axis_aligned_plate(holes)
    pc, rep = build_polycube(v, f)
    assert rep["bijective"] and rep["polycube"]["genus"] == holes
    # Near-cubic cells: x widths 0.5, 0.9, 1.3, ... and y widths 0.8, 0.7, 1.4 in cubes of 0.45.
    xs = np.cumsum(np.r_[0, 0.5 + np.arange(2 * holes + 1) % 3 * 0.4])
    nx, ny = np.round(np.diff(xs) / 0.45).astype(int), np.array([2, 2, 3])
    hole_cubes = sum(nx[1::2]) * ny[1]
    assert len(pc.cubes) == nx.sum() * ny.sum() - hole_cubes
    # meccano.mesh builds it itself for genus > 0.
    res = meccano.mesh(v, f, min_level=3)
    _, inverted = meccano.tet_quality(res.points, res.tets)
    assert not inverted.any() and res.report["polycube"]["automatic"] and res.report["polycube"]["genus"] == holes
    # The command writes the file and the picture; meccano mesh reads it back.
    src, pj, png = tmp_path / "plate.obj", tmp_path / "p.json", tmp_path / "p.png"
    meshio.write(src, meshio.Mesh(v, [("triangle", f)]))
    r = run_cli("polycube", src, "-o", pj, "--png", png)
    assert r.returncode == 0, r.stderr
    assert f"genus {holes}" in r.stdout and png.stat().st_size > 20_000
    assert (read_polycube(pj).cubes == pc.cubes).all()


def _assert_valid_on_its_polycube(res, cubes, genus, hausdorff=0.01):
    """Zero inverted by exact predicates, boundary on the surface, and the boundary nodes'
    parametric coordinates on the polycube's boundary: around each, both cubes and empty cells."""
    _, inverted = meccano.tet_quality(res.points, res.tets)
    pcs = res.report["polycube"]
    assert not inverted.any() and pcs["automatic"] and pcs["genus"] == genus
    assert res.report["hausdorff_rel"] < hausdorff
    o, e = np.array(pcs["origin"]), pcs["edge"]
    qb = (res.parametric[res.boundary] - o) / e
    assert np.isclose(qb, np.round(qb), atol=1e-9).any(axis=1).all()
    solid = {tuple(c) for c in np.asarray(cubes).tolist()}
    offsets = np.array([[dx, dy, dz] for dx in (-0.25, 0.25) for dy in (-0.25, 0.25) for dz in (-0.25, 0.25)])
    for p in qb[:: max(1, len(qb) // 2000)]:
        around = [tuple(c) in solid for c in np.floor(p + offsets).astype(int).tolist()]
        assert any(around) and not all(around), p


@pytest.mark.parametrize("name", ["torus", "torus-var", "double-torus", "knot-tube", "torus-turned", "rocker-arm"])
def test_automatic_polycube_for_curved_solids_maps_one_to_one_and_meshes_valid(name):
    from scipy.spatial.transform import Rotation

    from meccano.polycube import build_polycube

    double = np.array([[x, y, 0] for x in range(5) for y in range(3) if (x, y) not in ((1, 1), (3, 1))])
    if name.startswith("torus"):
        # the varying tube radius: the map's cut starts fall on sliver triangles of the input
        v, f, _ = toroid_torus(6, small=(lambda u: 0.8 * (1.0 + 0.5 * np.cos(u))) if name == "torus-var" else None)
        genus = 1
        if name == "torus-turned":  # moved, scaled and turned off the axes: the alignment finds them
            v = v @ Rotation.from_euler("xyz", [20, 35, 10], degrees=True).as_matrix().T * 7.0 + 3.0
    elif name == "double-torus":
        v, f, _ = smoothed_polycube(double, n=6, iterations=40, scale=10.0)
        genus = 2
    elif name == "rocker-arm":
        from pathlib import Path

        v, f, _ = meccano.surface.read_surface_arrays(Path(__file__).parent.parent / "data" / "surfaces" / "rocker-arm.obj")
        genus = 1
    else:
        from meccano.testing import knot_tube_cubes, lattice_trefoil

        v, f, _ = smoothed_polycube(knot_tube_cubes(lattice_trefoil(1.2)), n=3, iterations=40, scale=5.0)
        genus = 1
    pc, rep = build_polycube(v, f)
    # the map is proven one-to-one by the exact chart validation, on a polycube of the right genus
    assert rep["bijective"] and rep["polycube"]["genus"] == genus
    assert rep["polycube"]["corner_valences"] == [(3, rep["polycube"]["corners"])]
    # the varying torus at the default levels, where its refinement once ran to the level cap
    res = meccano.mesh(v, f) if name == "torus-var" else meccano.mesh(v, f, min_level=3)
    # the rocker arm's surface error is 1.3 % of the diagonal (the 1 % target is missed there, see
    # docs/parts/polycube.md); the others' are under 0.4 %
    _assert_valid_on_its_polycube(res, pc.cubes, genus, 0.02 if name == "rocker-arm" else 0.01)
    assert res.report["polycube"]["cubes"] == len(pc.cubes)


def test_automatic_polycube_says_why_it_cannot_build_one():
    from meccano.polycube import PolycubeBuildError, build_curved_polycube

    v, f, _ = toroid_torus(3)
    # so much smoothing that one chart keeps the handle: each weight's reason is named
    with pytest.raises(PolycubeBuildError, match="handle is left uncut") as e:
        build_curved_polycube(v, f, betas=(60.0,))
    assert e.value.kind == "no_valid_labelling"


def test_graph_cut_source_side_is_the_residual_reach_of_a_maximum_flow():
    """The labelling's min cut (the core's Boykov-Kolmogorov max-flow) is the smallest source
    side: the nodes scipy's maximum flow leaves reachable from s in the residual graph, on random
    graphs with ties, repeated and opposite arcs, nodes joined to both terminals."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import breadth_first_order, maximum_flow

    from meccano.polycube_label import _source_side

    rng = np.random.default_rng(3)
    for trial in range(40):
        n = 40 if trial % 2 else 400
        s, t = n, n + 1
        from_s, to_t = rng.integers(0, 4, n), rng.integers(0, 4, n)
        i, j = rng.integers(0, n, 4 * n), rng.integers(0, n, 4 * n)
        pw = np.where(i != j, rng.integers(0, 4, 4 * n), 0)  # small integers: many minimum cuts tie
        tails = np.r_[np.full(n, s), np.arange(n), i]
        heads = np.r_[np.arange(n), np.full(n, t), j]
        caps = np.r_[from_s, to_t, pw]
        g = sp.csr_matrix((caps.astype(np.int32), (tails, heads)), shape=(n + 2, n + 2))
        resid = (g - maximum_flow(g, s, t, method="dinic").flow).tocsr()
        resid.data = (resid.data > 0).astype(np.int8)
        resid.eliminate_zeros()
        want = np.sort(breadth_first_order(resid, s, directed=True, return_predecessors=False))
        side = _source_side(from_s, to_t, i, j, pw)
        assert np.array_equal(np.r_[np.flatnonzero(side), s], want)
    with pytest.raises(meccano.MeccanoError, match="capacities"):
        _source_side(np.array([1, -1]), np.array([0, 0]), np.array([0]), np.array([1]), np.array([1]))


def test_face_positions_give_the_polycube_edges_the_arcs_lengths():
    """Each arc of a chart layout becomes a polycube edge between two planes: with the arcs in
    the fit, the edges' lengths are much closer to the arcs' lengths on the surface than with the
    charts' mean coordinates alone (on a torus, whose round tube puts the corners well inside the
    charts' mean planes), and the planes stay in the arcs' order."""
    from meccano import polycube_fit as fit
    from meccano import polycube_label as lab
    from meccano.polycube import own_frame

    v, f, _ = toroid_torus(6)
    v = own_frame(v)
    adj = lab.adjacency(v, f)
    _, area = lab.normals_areas(v, f)
    labels, _ = lab.label(v, f, 1.0, adj)
    lay = lab.analyse(labels, f, adj, len(v))

    def misfit(arc_weight):
        pos, delta = fit.face_positions(lay, v, f, area, arc_weight)
        out = []
        for c, d, verts in lay.arcs:
            ax = 3 - lay.chart_label[c] // 2 - lay.chart_label[d] // 2
            ends = [[x for x in lay.corners[p] if x not in (c, d)][0] for p in (verts[0], verts[-1])]
            edge = (pos[ends[1]] - pos[ends[0]]) * np.sign(v[verts[-1], ax] - v[verts[0], ax])
            assert edge >= 0.999 * delta  # the arc's order, at least delta apart
            out.append(abs(edge - fit._cumulative_length(v, verts)[-1]))
        return np.mean(out)
    assert misfit(fit.ARC_WEIGHT) < 0.5 * misfit(0.0)


def test_the_labelling_smoothness_cost_is_the_potts_metric_with_opposites_weighted():
    """The graph cut's pair cost: nothing between equal labels, the edge weight between labels
    on different axes, K times it between opposite labels (+x and -x), for every label pair;
    and a chart layout's corners and charts read off the labelling (torus: 10 charts, 16
    corners, each on three charts of three axes)."""
    from meccano import polycube_label as lab
    from meccano.polycube import own_frame

    la, lb = np.meshgrid(np.arange(6), np.arange(6), indexing="ij")
    la, lb = la.ravel(), lb.ravel()
    w = np.linspace(0.5, 2.0, len(la))
    for k in (2.0, 1e4):
        expect = np.where(la == lb, 0.0, np.where(la // 2 == lb // 2, k * w, w))
        assert np.array_equal(lab._pair_cost(la, lb, w, k), expect)
    v, f, _ = toroid_torus(6)
    v = own_frame(v)
    adj = lab.adjacency(v, f)
    labels, _ = lab.label(v, f, 1.0, adj)
    lay = lab.analyse(labels, f, adj, len(v))
    assert len(lay.chart_label) == 10 and len(lay.corners) == 16
    for x, cs in lay.corners.items():
        assert sorted(lay.chart_label[list(cs)] // 2) == [0, 1, 2]
        assert set(lay.chart[(f == x).any(axis=1)].tolist()) == set(cs)


def test_a_cut_probed_with_one_sweep_and_continued_gives_the_uninterrupted_cuts_labels():
    """The build's probe (one sweep, then the cut continued from its labels) ends at the labels
    one uninterrupted cut gives: on the torus and the varying torus at beta 1 and 3 (the varying
    torus's beta 1 layout is invalid, its beta 3 the one built) and on the rocker arm at beta 8,
    turned as the build turns it, whose cut takes three sweeps (a continuation cut short after
    one sweep fails here); so giving up a weight on its probe is the only change the probe
    makes."""
    from pathlib import Path

    from meccano import polycube_label as lab
    from meccano.polycube import own_frame

    rocker = meccano.surface.read_surface_arrays(Path(__file__).parent.parent / "data" / "surfaces" / "rocker-arm.obj")
    solids = [(toroid_torus(6), (1.0, 3.0)), (toroid_torus(6, small=lambda u: 0.8 * (1.0 + 0.5 * np.cos(u))), (1.0, 3.0)),
              (rocker, (8.0,))]
    probe_differs = False  # the continuation has work to do somewhere
    for (v, f, _), betas in solids:
        v = own_frame(v)
        rot, _, _ = lab.align_rotation(v, f)  # as the build turns it (the rocker arm's is not the identity)
        v = (v - v.mean(axis=0)) @ rot.T
        adj = lab.adjacency(v, f)
        for beta in betas:
            whole, whole_cut = lab.label(v, f, beta, adj)
            _, probe_cut = lab.label(v, f, beta, adj, sweeps=1)
            probe_differs |= not np.array_equal(probe_cut, whole_cut)
            continued, continued_cut = lab.label(v, f, beta, adj, start=probe_cut)
            assert np.array_equal(continued_cut, whole_cut)
            assert np.array_equal(continued, whole)
    assert probe_differs


def _hub_and_arm(n=3):
    """A made solid like a rocker arm: a thick ring (3 by 4 by 4 cubes, a 2 by 2 bore through x)
    with a thin arm (1 cube thick in x) out of its side, smoothed: its x faces lie at two depths."""
    hub = [[x, y, z] for x in range(3) for y in range(4) for z in range(4) if not (y in (1, 2) and z in (1, 2))]
    arm = [[1, y, z] for y in range(4, 8) for z in range(1, 3)]
    return smoothed_polycube(np.array(hub + arm), n=n, iterations=40, scale=1.0)


def test_depth_levels_are_the_two_depths_of_a_direction_and_scale_free():
    from meccano import polycube_label as lab
    from meccano.polycube_levels import depth_levels

    v, f, _ = _hub_and_arm()
    n, area = lab.normals_areas(v, f)
    levels = depth_levels(v, f, n, area)
    # +x: the arm's face at x = 2 and the hub's at x = 3; -x: depth -x, the hub's -0 and the arm's -1
    assert np.allclose(levels[0], (2.0, 3.0), atol=0.1), levels[0]
    assert np.allclose(levels[1], (-1.0, 0.0), atol=0.1), levels[1]
    # moved and scaled: the same split, the depths moved and scaled with it
    moved = depth_levels(v * 7.0 + 3.0, f, n, area * 49.0)
    for d in range(6):
        assert (levels[d] is None) == (moved[d] is None)
        if levels[d] is not None:
            assert np.allclose(np.array(moved[d]), 7.0 * np.array(levels[d]) + 3.0 * lab.DIRS[d].sum(), atol=1e-9)
    # a box's faces each lie at one depth: no levels
    vb, fb, _ = smoothed_polycube(np.array([[x, y, z] for x in range(2) for y in range(2) for z in range(2)]), n=3)
    nb, ab = lab.normals_areas(vb, fb)
    assert depth_levels(vb, fb, nb, ab) == [None] * 6


def test_the_least_distorted_choice_keeps_the_candidate_of_least_map_distortion():
    """On the made hub and arm: every candidate named in the report is valid, the one kept has the
    least mean distortion of them and is the map that candidate gives built alone, the first
    plain candidate is what the default keeps, and the kept layout meshes valid."""
    from meccano.polycube import build_curved_polycube

    v, f, _ = _hub_and_arm()
    first, rep_first = build_curved_polycube(v, f)
    pc, rep = build_curved_polycube(v, f, choose="least_distorted")
    cands = rep["candidates"]
    assert len(cands) > 1 and any(w is not None for _, w, _, _ in cands)  # depth-level candidates were built
    assert rep["mean_conformal_distortion"] == min(s for _, _, _, s in cands)
    assert rep["bijective"] and rep["polycube"]["genus"] == 1
    # the default keeps the first valid plain labelling, the first candidate
    assert cands[0][:2] == (rep_first["beta"], None) and rep_first["mean_conformal_distortion"] == cands[0][3]
    assert rep_first["candidates"] == cands[:1]
    # the kept candidate, built alone, gives the same map
    alone, rep_alone = build_curved_polycube(v, f, betas=(rep["beta"],),
                                             depth_weights=() if rep["depth_weight"] is None else (rep["depth_weight"],),
                                             choose="least_distorted")
    assert np.array_equal(alone.vertex_map, pc.vertex_map) and np.array_equal(alone.cubes, pc.cubes)
    res = meccano.mesh(v, f, polycube=pc, min_level=3)
    _, inverted = meccano.tet_quality(res.points, res.tets)
    assert not inverted.any() and res.report["hausdorff_rel"] < 0.01
    with pytest.raises(ValueError, match="choose"):
        build_curved_polycube(v, f, choose="best")


def test_polycube_command_chooses_the_least_distorted_layout_on_request(tmp_path):
    from meccano.polycube import build_polycube

    v, f, _ = _hub_and_arm()
    src, pj = tmp_path / "hub.obj", tmp_path / "p.json"
    meshio.write(src, meshio.Mesh(v, [("triangle", f)]))
    r = run_cli("polycube", src, "-o", pj, "--choose", "least_distorted")
    assert r.returncode == 0, r.stderr
    pc, rep = build_polycube(meshio.read(src).points, f, choose="least_distorted")
    assert f"of {len(rep['candidates'])} valid candidate(s)" in r.stdout and f"beta {rep['beta']:g}" in r.stdout
    assert np.array_equal(read_polycube(pj).cubes, pc.cubes)
    r = run_cli("polycube", src, "-o", pj, "--choose", "best")
    assert r.returncode == 2 and "invalid choice" in r.stderr
