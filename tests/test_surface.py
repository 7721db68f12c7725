"""Surface intake on the bundled real surfaces, every reader, the CLI, and fuzzed files."""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import meccano
from meccano import MeccanoError
from meccano.surface import (DisconnectedSurfaceError, GenusError, InvalidSurfaceDataError,
                             NonManifoldSurfaceError, OpenSurfaceError, SurfaceError,
                             SurfaceReadError, check_surface, format_defects, format_report, read_surface,
                             read_surface_arrays, write_surface)

DATA = Path(__file__).resolve().parent.parent / "data" / "surfaces"
BUNNY, COW, ROCKER = DATA / "stanford-bunny.obj", DATA / "cow.obj", DATA / "rocker-arm.obj"
SPOT, NEFERTITI, FANDISK = DATA / "spot.obj", DATA / "nefertiti.obj", DATA / "fandisk.obj"


def sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def edges_of(faces):
    e = np.sort(np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0, return_counts=True)


def assert_closed_manifold_genus0(surf):
    """Independent numpy checks of what the report claims."""
    edges, counts = edges_of(surf.faces)
    assert np.all(counts == 2), "every edge in exactly two triangles"
    chi = len(np.unique(surf.faces)) - len(edges) + len(surf.faces)
    assert chi == 2
    # Oriented: each directed edge appears once (the two faces traverse a shared edge oppositely).
    f = surf.faces
    directed = np.vstack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    assert len(np.unique(directed, axis=0)) == len(directed)
    a, b, c = (surf.vertices[f[:, k]] for k in range(3))
    assert np.einsum("ij,ij->i", a, np.cross(b, c)).sum() > 0, "outward normals enclose positive volume"


# --- the real surfaces ------------------------------------------------------------------------

def test_bunny_has_five_holes_and_is_rejected_naming_them():
    with pytest.raises(OpenSurfaceError) as exc:
        read_surface(BUNNY)
    rep = exc.value.report
    assert len(rep["boundary_loops"]) == 5
    assert rep["boundary_edges"] == 223
    assert sum(l["edges"] for l in rep["boundary_loops"]) == 223
    assert rep["euler_characteristic"] == -3 and rep["genus"] == 0
    assert "5 open boundary loops" in str(exc.value) and "223 boundary edges" in str(exc.value)
    # Each loop's vertices are input indices whose positions are those in the file.
    v, _, _ = read_surface_arrays(BUNNY)
    for d in exc.value.defects:
        assert d["kind"] == "boundary_loop"
        np.testing.assert_array_equal(v[d["vertices"]], np.array(d["positions"]))


def test_bunny_fill_holes_gives_a_watertight_manifold_genus0_surface_without_self_intersections():
    before = sha(BUNNY)
    surf = read_surface(BUNNY, fill_holes=True)
    assert sha(BUNNY) == before
    r = surf.report
    assert surf.valid and r["genus"] == 0 and r["boundary_edges"] == 0
    assert r["self_intersections"] == 0 and r["components"] == 1
    assert r["non_manifold_edges"] == 0 and r["non_manifold_vertices"] == 0
    assert len(r["filled_holes"]) == 5
    assert sorted(h["boundary_edges"] for h in r["filled_holes"]) == sorted(
        l["edges"] for l in read_surface(BUNNY, strict=False).report["boundary_loops"])
    assert_closed_manifold_genus0(surf)
    # Patches are refined to the surrounding size: edges touching new vertices are about as long
    # as the mesh's edges (not a fan of long slivers across the hole).
    new = surf.input_vertex < 0
    assert new.sum() > 0
    edges, _ = edges_of(surf.faces)
    length = np.linalg.norm(surf.vertices[edges[:, 0]] - surf.vertices[edges[:, 1]], axis=1)
    touches_new = new[edges[:, 0]] | new[edges[:, 1]]
    ratio = length[touches_new].mean() / length[~touches_new].mean()
    assert 0.5 < ratio < 2.0, ratio
    # The old surface is kept as it was: every original vertex keeps its position.
    v, _, _ = read_surface_arrays(BUNNY)
    old = ~new
    np.testing.assert_array_equal(surf.vertices[old], v[surf.input_vertex[old]])


def test_cow_names_its_non_manifold_vertex():
    with pytest.raises(NonManifoldSurfaceError) as exc:
        read_surface(COW)
    nmv = [d for d in exc.value.defects if d["kind"] == "non_manifold_vertex"]
    assert len(nmv) == 1
    (i,), (p,) = nmv[0]["vertices"], nmv[0]["positions"]
    v, f, _ = read_surface_arrays(COW)
    np.testing.assert_array_equal(v[i], p)
    assert f"vertex {i} at" in str(exc.value)
    # Independent check: the triangles around vertex i form two fans.
    around = f[(f == i).any(axis=1)]
    parent = list(range(len(around)))

    def find(x):
        while parent[x] != x:
            x = parent[x]
        return x
    for a in range(len(around)):
        for b in range(a + 1, len(around)):
            if len(set(around[a]) & set(around[b])) == 2:
                parent[find(a)] = find(b)
    assert len({find(x) for x in range(len(around))}) == 2
    assert exc.value.report["euler_characteristic"] == 1


def test_rocker_arm_is_a_valid_solid_of_genus_one_that_the_cube_map_refuses():
    surf = read_surface(ROCKER)  # genus > 0 is no defect: meccano mesh meshes it on a polycube
    assert surf.valid and surf.genus == 1 and surf.report["defects"] == []
    assert surf.report["boundary_edges"] == 0 and surf.report["euler_characteristic"] == 0
    assert "VALID: closed, manifold, no self-intersections, genus 1" in format_report(surf.report)
    with pytest.raises(GenusError) as exc:
        surf.require_genus_0("the cube map")
    assert exc.value.genus == 1
    assert "genus 1" in str(exc.value) and "polycube" in str(exc.value) and "rocker-arm" in str(exc.value)


def test_spot_is_closed_genus0_after_merging():
    surf = read_surface(SPOT)
    assert surf.valid and surf.genus == 0
    assert len(surf.vertices) == 2930 and len(surf.faces) == 5856
    # The same surface as a triangle soup (every corner its own vertex, as UV-seamed or STL
    # exports store it), nudged below the tolerance: merging restores the 2930 vertices.
    v, f, _ = read_surface_arrays(SPOT)
    soup = v[f].reshape(-1, 3)
    rng = np.random.default_rng(1)
    diag = np.linalg.norm(np.ptp(v, axis=0))
    soup = soup + rng.uniform(-1e-10, 1e-10, soup.shape) * diag
    merged = check_surface(soup, np.arange(len(soup)).reshape(-1, 3))
    assert len(merged.vertices) == 2930 and merged.valid and merged.genus == 0
    assert merged.report["cleaning"]["merged_vertices"] == len(soup) - 2930
    # Without merging the soup is 5856 separate triangles with open edges.
    with pytest.raises(SurfaceError):
        check_surface(soup, np.arange(len(soup)).reshape(-1, 3), merge_tolerance=0.0)


@pytest.mark.parametrize("path", [NEFERTITI, FANDISK])
def test_valid_genus0_surfaces(path):
    surf = read_surface(path)
    assert surf.valid and surf.genus == 0 and surf.report["self_intersections"] == 0
    assert_closed_manifold_genus0(surf)


# --- readers ----------------------------------------------------------------------------------

@pytest.mark.parametrize("suffix,kwargs", [(".stl", {"binary": False}), (".stl", {"binary": True}),
                                           (".ply", {}), (".ply", {"binary": False}), (".off", {}),
                                           (".vtk", {}), (".vtu", {})])
def test_every_format_reads_spot_the_same(tmp_path, suffix, kwargs):
    v, f, _ = read_surface_arrays(SPOT)
    path = tmp_path / f"spot{suffix}"
    meshio.write(path, meshio.Mesh(v, [("triangle", f)]), **kwargs)
    surf = read_surface(path)
    assert surf.valid and surf.genus == 0
    assert (len(surf.vertices), len(surf.faces)) == (2930, 5856)


def test_obj_quads_are_split_and_polygons_rejected(tmp_path):
    cube = ["v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0", "v 0 0 1", "v 1 0 1", "v 1 1 1", "v 0 1 1",
            "vt 0 0", "vn 0 0 1",
            "f 1/1/1 4/1/1 3/1/1 2/1/1", "f 5//1 6//1 7//1 8//1", "f 1 2 6 5", "f 2 3 7 6",
            "f 3 4 8 7", "f 4 1 5 8"]
    p = tmp_path / "cube.obj"
    p.write_text("\n".join(cube) + "\n")
    surf = read_surface(p)
    assert surf.quads_split == 6 and len(surf.faces) == 12 and surf.valid
    assert abs(surf.report["signed_volume"] - 1.0) < 1e-12
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 2 0\nf 1 2 3 4 5\n")
    with pytest.raises(SurfaceReadError, match="line 6.*more than 4 corners"):
        read_surface(p)


def test_off_quads_comments_and_spacing_are_read_and_polygons_rejected(tmp_path):
    p = tmp_path / "cube.off"
    p.write_text("OFF\n# a unit cube of quads\n8  6  12\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n"
                 "1 1 1\n0 1 1\n4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n")
    surf = read_surface(p)
    assert surf.valid and surf.quads_split == 6 and abs(surf.report["signed_volume"] - 1) < 1e-12
    p.write_text("OFF\n5 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 2 0\n5 0 1 2 4 3\n")
    with pytest.raises(SurfaceReadError, match="line 8.*more than 4 corners"):
        read_surface(p)


def test_ply_quads_are_split_and_polygons_rejected(tmp_path):
    head = ("ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
            "property float z\nelement face {n}\nproperty list uchar int vertex_indices\nend_header\n"
            "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 2 0\n")
    p = tmp_path / "q.ply"
    p.write_text(head.format(n=2) + "4 0 1 2 3\n3 3 2 4\n")
    assert len(read_surface_arrays(p)[1]) == 3
    p.write_text(head.format(n=1) + "5 0 1 2 4 3\n")
    with pytest.raises(SurfaceReadError, match="polygons with 5 corners"):
        read_surface_arrays(p)


def test_read_errors_are_typed(tmp_path):
    with pytest.raises(SurfaceReadError, match="no such file"):
        read_surface(tmp_path / "missing.obj")
    (tmp_path / "x.xyz").write_text("1 2 3\n")
    with pytest.raises(SurfaceReadError, match="unknown surface format"):
        read_surface(tmp_path / "x.xyz")
    (tmp_path / "tet.vtu").write_text("")
    meshio.write(tmp_path / "tet.vtu", meshio.Mesh(np.eye(4, 3), [("tetra", np.array([[0, 1, 2, 3]]))]))
    with pytest.raises(SurfaceReadError, match="tetra cells"):
        read_surface(tmp_path / "tet.vtu")
    assert issubclass(SurfaceReadError, MeccanoError) and issubclass(SurfaceError, MeccanoError)


def test_array_input_defects_are_typed():
    tet_v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    tet_f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    assert check_surface(tet_v, tet_f).valid
    with pytest.raises(InvalidSurfaceDataError, match="empty"):
        check_surface(np.zeros((0, 3)), np.zeros((0, 3), dtype=int))
    bad = tet_v.copy()
    bad[2, 1] = np.nan
    with pytest.raises(InvalidSurfaceDataError, match="vertex 2"):
        check_surface(bad, tet_f)
    with pytest.raises(InvalidSurfaceDataError, match="do not exist"):
        check_surface(tet_v, np.vstack([tet_f, [[0, 1, 9]]]))
    with pytest.raises(InvalidSurfaceDataError, match="N by 3"):
        check_surface(tet_v[:, :2], tet_f)
    two = np.vstack([tet_v, tet_v + 5])
    with pytest.raises(DisconnectedSurfaceError, match="2 separate connected pieces"):
        check_surface(two, np.vstack([tet_f, tet_f + 4]))
    # An inside-out tetrahedron is turned outward, not rejected.
    s = check_surface(tet_v, tet_f[:, ::-1])
    assert s.valid and s.report["flipped_faces"] == 4


# --- the command line -------------------------------------------------------------------------

def run_cli(*args):
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    return subprocess.run([sys.executable, "-m", "meccano", *map(str, args)], capture_output=True,
                          text=True, env=env, timeout=300)


def test_check_exit_codes_and_json(tmp_path):
    ok = run_cli("check", FANDISK)
    assert ok.returncode == 0 and "VALID" in ok.stdout
    # Genus 1 is no defect: meshable with a polycube, so the check passes and says so.
    handle = run_cli("check", ROCKER, "--json")
    assert handle.returncode == 0
    rep = json.loads(handle.stdout)
    assert rep["genus"] == 1 and rep["defects"] == [] and rep["valid"] and rep["meshable_with"] == "polycube"
    text = run_cli("check", ROCKER)
    assert text.returncode == 0 and "--polycube" in text.stdout
    # Other defects still fail: an open surface (one triangle).
    open_tri = tmp_path / "open.obj"
    open_tri.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    bad = run_cli("check", open_tri, "--json")
    assert bad.returncode == 1 and json.loads(bad.stdout)["meshable_with"] is None
    missing = run_cli("check", tmp_path / "nothing.stl")
    assert missing.returncode == 2 and "no such file" in missing.stderr


def test_check_json_is_strict_even_with_nan_coordinates(tmp_path):
    p = tmp_path / "nan.obj"
    p.write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    r = run_cli("check", p, "--json")
    assert r.returncode == 1
    rep = json.loads(r.stdout, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert rep["defects"][0]["kind"] == "non_finite" and rep["defects"][0]["positions"][0][0] is None


def test_check_reports_what_the_api_raises():
    """The mesher goes through read_surface, so it must reject with check's own defect text."""
    out = run_cli("check", COW).stdout
    with pytest.raises(SurfaceError) as exc:
        read_surface(COW)
    assert format_defects(exc.value.report) in out
    assert format_defects(exc.value.report) in str(exc.value)


def test_check_fill_holes_writes_a_valid_closed_surface_atomically(tmp_path):
    before = sha(BUNNY)
    out = tmp_path / "closed.obj"
    r = run_cli("check", BUNNY, "--fill-holes", "-o", out)
    assert r.returncode == 0, r.stdout + r.stderr
    assert sha(BUNNY) == before
    assert [p.name for p in tmp_path.iterdir()] == ["closed.obj"], "no temporary file left behind"
    again = read_surface(out)
    assert again.valid and again.genus == 0
    # Not valid -> not written.
    out2 = tmp_path / "open.obj"
    r = run_cli("check", BUNNY, "-o", out2)
    assert r.returncode == 1 and not out2.exists() and "not written" in r.stderr


def test_write_surface_round_trips(tmp_path):
    surf = read_surface(FANDISK)
    for suffix in (".obj", ".stl", ".ply", ".off", ".vtu"):
        p = tmp_path / f"f{suffix}"
        write_surface(p, surf)
        back = read_surface(p)
        assert (len(back.vertices), len(back.faces)) == (len(surf.vertices), len(surf.faces))
        # STL stores triangle corners, so the vertex order may change: compare as sets.
        srt = lambda a: a[np.lexsort(a.T[::-1])]
        np.testing.assert_allclose(srt(back.vertices), srt(surf.vertices), rtol=0,
                                   atol=1e-5 * np.ptp(surf.vertices))


# --- fuzzing the readers ----------------------------------------------------------------------

def _spot_in(fmt_suffix, tmp_path, **kw):
    v, f, _ = read_surface_arrays(SPOT)
    keep = f[:300]
    p = tmp_path / f"small{fmt_suffix}"
    meshio.write(p, meshio.Mesh(v, [("triangle", keep)]), **kw)
    return p.read_bytes()


SUFFIXES = [".obj", ".stl", ".ply", ".off", ".vtk", ".vtu"]


def _must_be_clean(path):
    before = sha(path)
    try:
        read_surface(path, strict=False)
    except MeccanoError:
        pass
    assert sha(path) == before


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=2000), suffix=st.sampled_from(SUFFIXES))
def test_random_bytes_give_a_clean_error(tmp_path, data, suffix):
    p = tmp_path / f"fuzz{suffix}"
    p.write_bytes(data)
    _must_be_clean(p)


@pytest.fixture(scope="module")
def real_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("real")
    files = {".obj": SPOT.read_bytes()[:60000]}
    for suffix, kw in [(".stl", {"binary": True}), (".ply", {}), (".off", {}), (".vtk", {}), (".vtu", {})]:
        files[suffix] = _spot_in(suffix, d, **kw)
    files[".stl-ascii"] = _spot_in(".stl", d, binary=False)
    return files


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(SUFFIXES + [".stl-ascii"]), cut=st.floats(0, 1), flip=st.integers(0, 2**31))
def test_truncated_and_corrupted_real_files_give_a_clean_error(tmp_path, real_files, which, cut, flip):
    data = bytearray(real_files[which])
    data = data[: int(cut * len(data))]
    if data and flip % 3 == 0:  # also corrupt one byte
        data[flip % len(data)] ^= 1 << (flip % 8)
    p = tmp_path / ("fuzz.stl" if which == ".stl-ascii" else f"fuzz{which}")
    p.write_bytes(bytes(data))
    _must_be_clean(p)


@pytest.mark.timeout(20)
@pytest.mark.parametrize("header", [b"ply\n", b"ply\nformat ascii 1.0\n", b"ply\nformat ascii 1.0\nelement vertex 3\n",
                                    b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n\n\n"])
def test_ply_cut_inside_its_header_is_an_error_not_a_hang(tmp_path, header):
    # meshio's PLY header loop never ends at end of file; found by the fuzz test above.
    p = tmp_path / "cut.ply"
    p.write_bytes(header)
    with pytest.raises(MeccanoError):
        read_surface(p)
    from meccano.io import read_tet_mesh
    with pytest.raises(MeccanoError):
        read_tet_mesh(p)


def test_public_names():
    assert meccano.read_surface is read_surface and issubclass(meccano.SurfaceError, MeccanoError)
