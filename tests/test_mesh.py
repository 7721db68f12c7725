"""meccano.mesh and `meccano mesh` end to end on small synthetic surfaces (Pi from the cube
parameterization) and on the bundled real files for the rejections."""
from __future__ import annotations

import hashlib
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import meccano
from meccano.surface import OpenSurfaceError, SurfaceError

DATA = Path(__file__).resolve().parent.parent / "data" / "surfaces"


def star_surface(n=10, axes=(1.4, 1.0, 0.7), bumps=((0.06, (3.0, 0.0, 2.0)),)):
    """A closed star-shaped triangle surface: a cube-face grid pushed radially onto a bumpy
    ellipsoid. Returns (V, F) outward oriented."""
    idx, V, F = {}, [], []
    for axis in range(3):
        for side in (0, 1):
            i, j = (axis + 1) % 3, (axis + 2) % 3

            def vid(a, b):
                key = [0, 0, 0]
                key[axis], key[i], key[j] = side * n, a, b
                key = tuple(key)
                if key not in idx:
                    idx[key] = len(V)
                    V.append(np.array(key, float) / n - 0.5)
                return idx[key]

            for a in range(n):
                for b in range(n):
                    p00, p10, p11, p01 = vid(a, b), vid(a + 1, b), vid(a + 1, b + 1), vid(a, b + 1)
                    F += [[p00, p10, p11], [p00, p11, p01]] if side else [[p00, p11, p10], [p00, p01, p11]]
    d = np.array(V)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = (1 + sum(a * np.cos(d @ np.array(w)) for a, w in bumps)) / np.linalg.norm(d / np.array(axes), axis=1)
    return d * r[:, None] + np.array([0.2, -0.1, 0.3]), np.array(F, dtype=np.int64)


@pytest.fixture(scope="module", params=["star", "spot", "fandisk", "nefertiti"])
def star(request):
    """A synthetic surface and three real ones (a scan with ears and horns, a CAD part with sharp
    edges, a scan with needle triangles) at the default tolerance."""
    if request.param == "star":
        v, f = star_surface()
        return v, f, meccano.mesh(v, f, eps_rel=1e-6, min_level=6)
    s = meccano.read_surface(DATA / f"{request.param}.obj", self_intersections=False)
    return s.vertices, s.faces, meccano.mesh(s.vertices, s.faces)


def faces_of(tets):
    t = np.asarray(tets)
    return np.vstack([t[:, [1, 2, 3]], t[:, [0, 3, 2]], t[:, [0, 1, 3]], t[:, [0, 2, 1]]])


def boundary_faces(tets):
    f = faces_of(tets)
    _, inv, cnt = np.unique(np.sort(f, axis=1), axis=0, return_inverse=True, return_counts=True)
    return f[cnt[inv.ravel()] == 1], cnt


def signed_volumes(p, t):
    a, b, c, d = (p[t[:, k]] for k in range(4))
    return np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6


def test_mesh_is_valid_conforming_with_a_closed_boundary_on_the_surface(star):
    v, f, res = star
    assert res.report["inverted"] == 0 and res.report["tets"] == len(res.tets) > 1000
    assert (signed_volumes(res.points, res.tets) > 0).all()
    bf, cnt = boundary_faces(res.tets)
    assert cnt.max() <= 2, "a face in more than two tetrahedra"
    # Closed manifold: every directed boundary edge once, its reverse once.
    e = np.vstack([bf[:, [0, 1]], bf[:, [1, 2]], bf[:, [2, 0]]])
    keys = {tuple(x) for x in e}
    assert len(keys) == len(e) and all((b, a) in keys for a, b in keys)
    bn = np.unique(bf)
    assert set(bn) == set(np.flatnonzero(res.boundary))
    assert len(bn) - len(e) // 2 + len(bf) == 2
    # Every boundary node lies on an input triangle.
    A, B, C = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(B - A, C - A)
    nn = np.einsum("ij,ij->i", n, n)
    diag = np.linalg.norm(v.max(0) - v.min(0))
    for x in res.points[bn]:
        plane = np.abs(np.einsum("ij,ij->i", n, x - A)) / np.sqrt(nn)
        w = [np.einsum("ij,ij->i", n, np.cross(P - x, Q - x)) / nn for P, Q in ((B, C), (C, A), (A, B))]
        inside = (w[0] >= -1e-9) & (w[1] >= -1e-9) & (w[2] >= -1e-9)
        assert (inside & (plane < 1e-9 * diag)).any(), f"boundary node {x} is not on the input surface"
    assert res.report["hausdorff_rel"] < 0.02


def test_parametric_coordinates_are_a_valid_mesh_of_the_cube(star):
    _, _, res = star
    o, edge = np.array(res.stats["cube_origin"]), res.stats["cube_edge"]
    u = (res.parametric - o) / edge
    assert u.min() >= -1e-12 and u.max() <= 1 + 1e-12
    assert (signed_volumes(u, res.tets) > 0).all()
    # Total parametric volume is the cube's; boundary nodes are on the cube's boundary.
    assert abs(signed_volumes(u, res.tets).sum() - 1.0) < 1e-9
    on = (np.abs(u) < 1e-12) | (np.abs(u - 1) < 1e-12)
    assert on[res.boundary].any(axis=1).all() and not on[~res.boundary].any(axis=1).any()


def test_no_tet_with_four_boundary_vertices_and_no_interior_face_with_three(star):
    _, _, res = star
    b = res.boundary
    assert not b[res.tets].all(axis=1).any()
    f = faces_of(res.tets)
    key, cnt = np.unique(np.sort(f, axis=1), axis=0, return_counts=True)
    assert not (b[key].all(axis=1) & (cnt == 2)).any()


def test_report_has_exactly_the_documented_keys(star):
    _, _, res = star
    rep = res.report
    assert set(rep) == {"nodes", "tets", "boundary_nodes", "boundary_faces", "inverted", "q1", "q2", "q3",
                        "times", "peak_memory_bytes", "hausdorff_abs", "hausdorff_rel", "hausdorff_bound_abs",
                        "hausdorff_bound_rel"}
    assert set(rep["times"]) == {"intake", "param", "refine", "chords", "map_boundary", "relocate", "sus", "report", "total"}
    q = meccano.quality_report(res.points, res.tets)
    assert rep["q1"] == q["q1"] and rep["q3"] == q["q3"]


def test_smaller_tolerance_gives_more_elements_and_a_closer_boundary():
    v, f = star_surface()
    a = meccano.mesh(v, f, eps_rel=4e-6, min_level=3)
    b = meccano.mesh(v, f, eps_rel=4e-7, min_level=3)
    assert b.report["tets"] > a.report["tets"]
    assert b.stats["max_distance"] < a.stats["max_distance"] <= a.stats["eps"]


def test_inputs_are_not_modified_and_bad_options_are_typed():
    v, f = star_surface(n=6)
    v0, f0 = v.copy(), f.copy()
    meccano.mesh(v, f, eps_rel=1e-5, min_level=3)
    assert (v == v0).all() and (f == f0).all()
    with pytest.raises(meccano.MeccanoError, match="one tolerance at most"):
        meccano.mesh(v, f, eps=1.0, eps_rel=1.0)
    with pytest.raises(meccano.MeccanoError, match="positive"):
        meccano.mesh(v, f, eps_rel=-1.0)


def test_polish_raises_mean_quality_and_keeps_the_minimum_and_the_bound():
    """--polish-sweeps: more SUS sweeps after untangling, the boundary sliding on the surface
    within the bound the mesh had; same elements, valid, mean q1 up, min q1 and bound not worse."""
    v, f = star_surface()
    plain = meccano.mesh(v, f, eps_rel=1e-6, min_level=6)
    polished = meccano.mesh(v, f, eps_rel=1e-6, min_level=6, polish_sweeps=100)
    assert np.array_equal(plain.tets, polished.tets)
    assert polished.report["inverted"] == 0
    assert polished.report["q1"]["mean"] > plain.report["q1"]["mean"] + 1e-3
    assert polished.report["q1"]["min"] >= plain.report["q1"]["min"]
    assert polished.report["hausdorff_bound_rel"] <= plain.report["hausdorff_bound_rel"] * (1 + 1e-12)
    assert (signed_volumes(np.asarray(polished.parametric), np.asarray(polished.tets)) > 0).all()
    with pytest.raises(meccano.MeccanoError, match="polish_sweeps"):
        meccano.mesh(v, f, polish_sweeps=-1)


def test_bad_surfaces_are_rejected_before_any_work():
    v, f = star_surface(n=6)
    with pytest.raises(OpenSurfaceError):
        meccano.mesh(v, f[1:])
    # Genus 1 with another defect (a hole): refused before a polycube is built.
    from meccano.testing import toroid_torus

    tv, tf, _ = toroid_torus(3)
    with pytest.raises(OpenSurfaceError):
        meccano.mesh(tv, tf[1:])


def run_cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "meccano", *map(str, args)], capture_output=True, text=True,
                          env={**os.environ, **(env or {})})


def run_cli_with_umask(umask, *args):
    """The CLI in a child process whose file mode creation mask is `umask`."""
    return subprocess.run([sys.executable, "-m", "meccano", *map(str, args)], capture_output=True, text=True,
                          preexec_fn=lambda: os.umask(umask))


def test_cli_writes_every_format_with_point_and_cell_data(tmp_path):
    import meshio

    v, f = star_surface(n=8)
    src = tmp_path / "star.obj"
    meshio.write(src, meshio.Mesh(v, [("triangle", f)]))
    for ext in ("vtu", "msh", "mesh"):
        out = tmp_path / f"m.{ext}"
        args = ["mesh", src, "-o", out, "--eps-rel", "2e-6", "--min-level", "3", "--quiet"]
        if ext == "vtu":
            args += ["--report", tmp_path / "r.json", "--png", tmp_path / "pic"]
        r = run_cli(*args)
        assert r.returncode == 0, r.stderr
        m = meshio.read(out)
        assert len(m.cells_dict["tetra"]) > 0
        if ext != "mesh":  # MEDIT stores only integer references
            assert m.point_data["parametric"].shape == (len(m.points), 3)
            assert set(m.cell_data) >= {"q1", "q2", "q3"}
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["inverted"] == 0 and "hausdorff_rel" in rep
    for name in ("section", "quality", "boundary"):
        assert (tmp_path / f"pic_{name}.png").stat().st_size > 10_000


def test_every_file_meccano_mesh_writes_honours_the_umask(tmp_path):
    """Mesh, report and the three pictures, written by the CLI in a process with umask 027:
    each gets 0640 (neither the temporary file's 0600 nor a fixed 0644)."""
    import meshio

    v, f = star_surface(n=6)
    src = tmp_path / "star.obj"
    meshio.write(src, meshio.Mesh(v, [("triangle", f)]))
    out = tmp_path / "out"
    r = run_cli_with_umask(0o027, "mesh", src, "-o", out / "m.vtu", "--eps-rel", "2e-6", "--min-level", "3",
                           "--quiet", "--report", out / "r.json", "--png", out / "pic")
    assert r.returncode == 0, r.stderr
    written = sorted(p.name for p in out.iterdir())
    assert written == ["m.vtu", "pic_boundary.png", "pic_quality.png", "pic_section.png", "r.json"]
    for name in written:
        assert stat.S_IMODE((out / name).stat().st_mode) == 0o640, name


def test_cli_names_a_bad_surface_once_and_says_how_to_repair_it(tmp_path):
    r = run_cli("mesh", DATA / "stanford-bunny.obj", "-o", tmp_path / "b.vtu")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert "OpenSurfaceError" in last and "--fill-holes" in last
    first_hole = next(line for line in r.stderr.splitlines() if "open boundary: a hole" in line)
    assert r.stderr.count(first_hole) == 1  # the defects listed once, not again in the error line
    assert not (tmp_path / "b.vtu").exists()


def test_cli_meshes_genus_one_with_an_automatic_polycube(tmp_path):
    import meshio

    from meccano.testing import toroid_torus

    v, f, _ = toroid_torus(6)
    src = tmp_path / "torus.obj"
    meshio.write(src, meshio.Mesh(v, [("triangle", f)]))
    # d(T): at the default 0.5 % bound this coarse polycube torus is left with 4 of 91,456
    # elements inverted (docs/parts/mesher.md, Not done); this test is about the polycube path.
    r = run_cli("mesh", src, "-o", tmp_path / "x.vtu", "--min-level", "3", "--eps-rel", "2e-7")
    assert r.returncode == 0, r.stderr
    assert "polycube: 12 cubes, genus 1" in r.stdout and (tmp_path / "x.vtu").exists()
    # the build is a stage of its own, not hidden in the intake
    assert "polycube " in r.stdout.split("stage times (s): ")[1].split("\n")[0]


def test_same_mesh_with_one_and_two_threads(tmp_path):
    import meshio

    v, f = star_surface(n=8)
    src = tmp_path / "star.obj"
    meshio.write(src, meshio.Mesh(v, [("triangle", f)]))
    digests = []
    for threads in ("1", "2"):
        out = tmp_path / f"t{threads}.vtu"
        r = run_cli("mesh", src, "-o", out, "--eps-rel", "1e-6", "--min-level", "6", "--quiet",
                    env={"RAYON_NUM_THREADS": threads})
        assert r.returncode == 0, r.stderr
        m = meshio.read(out)
        digests.append(hashlib.sha256(m.points.tobytes() + m.cells_dict["tetra"].tobytes()
                                      + m.point_data["parametric"].tobytes()).hexdigest())
    assert digests[0] == digests[1]


def test_a_mesh_that_cannot_be_untangled_is_a_typed_error_not_an_invalid_mesh():
    s = meccano.read_surface(DATA / "spot.obj", self_intersections=False)
    with pytest.raises(meccano.MeccanoError, match=r"untangling failed: \d+ of \d+ tetrahedra are still inverted"):
        meccano.mesh(s.vertices, s.faces, max_sweeps=1)


def test_report_peak_memory_is_the_mesher_process_own(tmp_path):
    # Linux's ru_maxrss survives fork and exec: a mesher started by a large process reported
    # its parent's peak (bench_mesh printed the same figure for every run after TetGen's).
    code = ("import subprocess, sys, numpy as np\n"
            "ballast = np.ones(80_000_000)\n"  # 640 MB resident in the parent
            f"subprocess.run([sys.executable, '-m', 'meccano', 'mesh', {str(DATA / 'spot.obj')!r}, '-o', "
            f"{str(tmp_path / 'm.vtu')!r}, '--report', {str(tmp_path / 'r.json')!r}, '--quiet'], check=True)\n")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
    peak = json.loads((tmp_path / "r.json").read_text())["peak_memory_bytes"]
    assert 10 * 2**20 < peak < 400 * 2**20


def test_the_papers_tolerance_cuts_the_bunnys_squeezed_ears_and_says_so():
    s = meccano.read_surface(DATA / "stanford-bunny.obj", fill_holes=True, self_intersections=False)
    paper = meccano.mesh(s.vertices, s.faces, eps_rel=2e-7)
    # d(T) bounds no distance: it cuts the ear tips the map squeezes into a corner of a cube face
    # (10 % of the diagonal), and the bound measured on its mesh says so (the default's is in
    # test_mesh_bound.py).
    assert paper.report["hausdorff_rel"] > 0.05
    assert paper.report["hausdorff_bound_rel"] >= paper.report["hausdorff_rel"]
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(meccano.MeccanoError, match="max_error_rel"):
            meccano.mesh(s.vertices, s.faces, max_error_rel=bad)


def test_nefertiti_at_the_papers_middle_size_is_valid():
    # Table 1's 470k size: the folds at the ears untangle only because each node takes its
    # barrier delta from its own tetrahedra (one delta for all nodes leaves some inverted).
    s = meccano.read_surface(DATA / "nefertiti.obj", self_intersections=False)
    res = meccano.mesh(s.vertices, s.faces, eps_rel=4.5e-10)
    rep = res.report
    assert rep["inverted"] == 0 and rep["tets"] > 400_000
    assert (signed_volumes(res.points, res.tets) > 0).all()
    assert rep["q1"]["mean"] > 0.72 and rep["q1"]["min"] > 0.03
    o, edge = np.array(res.stats["cube_origin"]), res.stats["cube_edge"]
    assert (signed_volumes((res.parametric - o) / edge, res.tets) > 0).all()


def test_an_element_budget_overrun_is_its_own_error():
    v, f = star_surface()
    with pytest.raises(meccano.ElementBudgetError, match="element budget exceeded: the refinement passed 2000 elements"):
        meccano.mesh(v, f, max_elements=2000)
    assert issubclass(meccano.ElementBudgetError, meccano.MeccanoError)
    assert meccano.mesh(v, f, max_elements=10 ** 7).report["inverted"] == 0
    with pytest.raises(meccano.OptionError, match="max_elements"):
        meccano.mesh(v, f, max_elements=0)
