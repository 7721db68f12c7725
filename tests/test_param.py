"""The cube map: bijective on real surfaces (through surface intake) and on synthetic shapes that
defeat naive schemes, Pi round trip, random points on the surface, typed errors."""
from pathlib import Path

import numpy as np
import pytest

import meccano
from meccano.param import cube_map

DATA = Path(__file__).resolve().parents[1] / "data" / "surfaces"


def icosphere(n):
    t = (1 + 5 ** 0.5) / 2
    v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
         [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6],
         [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
         [8, 6, 7], [9, 8, 1]]
    v = [list(map(float, p)) for p in v]
    for _ in range(n):
        mid, nf = {}, []
        for a, b, c in f:
            m = []
            for p, q in ((a, b), (b, c), (c, a)):
                key = (min(p, q), max(p, q))
                if key not in mid:
                    v.append([(v[p][i] + v[q][i]) / 2 for i in range(3)])
                    mid[key] = len(v) - 1
                m.append(mid[key])
            nf += [[a, m[0], m[2]], [b, m[1], m[0]], [c, m[2], m[1]], m]
        f = nf
    v = np.array(v)
    return v / np.linalg.norm(v, axis=1, keepdims=True), np.array(f)


def outward(v, f):
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    if np.einsum("ij,ij->i", a, np.cross(b, c)).sum() < 0:
        f = f[:, [0, 2, 1]]
    return v, f


def synthetic(name, n=4):
    s, f = icosphere(n)
    x, y, z = s.T
    if name == "ellipsoid":
        v = s * [10.0, 1.0, 1.0]
    elif name == "bumpy":
        r = 1 + 0.3 * np.sin(5 * x) * np.sin(5 * y) * np.sin(5 * z) + 0.15 * np.cos(7 * z)
        v = s * r[:, None]
    elif name == "dumbbell":
        rho = 1 - 0.85 * np.exp(-(x / 0.25) ** 2)
        v = np.stack([2 * x, rho * y, rho * z], axis=1)
    elif name == "ctube":
        th = x * np.radians(150)
        n_ = np.stack([np.cos(th), np.sin(th), 0 * th], axis=1)
        v = n_ * (1 + 0.22 * y)[:, None] + np.stack([0 * x, 0 * x, 0.22 * z], axis=1)
    else:
        raise ValueError(name)
    return outward(v, f)


def read(name):
    if name in REAL:
        s = meccano.read_surface(DATA / REAL[name][0], fill_holes=REAL[name][1])
        return s.vertices, s.faces
    return synthetic(name)


# Real surfaces through surface intake: spot's UV seams are merged, the bunny's holes filled.
REAL = {"nefertiti": ("nefertiti.obj", False), "fandisk": ("fandisk.obj", False), "spot": ("spot.obj", False),
        "bunny-filled": ("stanford-bunny.obj", True)}
SURFACES = ["nefertiti", "fandisk", "spot", "bunny-filled", "ellipsoid", "bumpy", "dumbbell", "ctube"]


@pytest.fixture(scope="module", params=SURFACES)
def mapped(request):
    v, f = read(request.param)
    return request.param, v, f, cube_map(v, f)


def random_cube_points(cm, n, rng):
    face = rng.integers(0, 6, n)
    st = rng.random((n, 2))
    q = np.empty((n, 3))
    axis, side = face // 2, (face % 2).astype(float)
    for k in range(n):
        a = axis[k]
        others = [i for i in range(3) if i != a]
        q[k, a] = side[k]
        q[k, others] = st[k]
    return cm.origin + cm.edge * q


def test_bijective_with_distortion_figures(mapped):
    name, v, f, cm = mapped
    assert cm.is_bijective()
    for c in cm.checks():
        assert c["flipped"] == 0 and c["degenerate"] == 0 and c["boundary_ok"], (name, c)
        assert abs(c["area"] - 1) < 1e-9
    d = cm.distortion()
    fr = [p["area_fraction"] for p in d["patches"]]
    assert abs(sum(fr) - 1) < 1e-9 and min(fr) > 0
    o = d["overall"]
    print(f"\n{name}: area ratio q01/q50/q99 {o['area_ratio']['q01']:.3g}/{o['area_ratio']['q50']:.3g}/"
          f"{o['area_ratio']['q99']:.3g}, conformal q50/q99 {o['conformal']['q50']:.3g}/{o['conformal']['q99']:.3g}, "
          f"patch area {min(fr):.3f}..{max(fr):.3f}")
    # Every cube point of a vertex lies on the cube boundary.
    q = (cm.vertex_cube_points - cm.origin) / cm.edge
    on = np.min(np.minimum(np.abs(q), np.abs(q - 1)), axis=1)
    assert np.all(on <= 1e-12)


def test_pi_round_trip(mapped):
    name, v, f, cm = mapped
    back, tri = cm.pi(cm.vertex_cube_points)
    diag = np.linalg.norm(v.max(0) - v.min(0))
    assert np.max(np.linalg.norm(back - v, axis=1)) <= 1e-9 * diag
    # The triangle Pi names holds the vertex.
    assert np.all(np.any(f[tri] == np.arange(len(v))[:, None], axis=1))


def test_random_cube_points_land_on_the_surface(mapped):
    name, v, f, cm = mapped
    rng = np.random.default_rng(3)
    p = random_cube_points(cm, 20000, rng)
    x, tri = cm.pi(p)
    a, b, c = v[f[tri, 0]], v[f[tri, 1]], v[f[tri, 2]]
    n = np.cross(b - a, c - a)
    nn = np.linalg.norm(n, axis=1)
    diag = np.linalg.norm(v.max(0) - v.min(0))
    assert np.all(np.abs(np.einsum("ij,ij->i", x - a, n)) / nn <= 1e-9 * diag)
    for e0, e1 in ((a, b), (b, c), (c, a)):
        s = np.einsum("ij,ij->i", np.cross(e1 - e0, x - e0), n)
        assert np.all(s >= -1e-9 * diag ** 2 * nn)


def test_user_cube_and_off_cube_points():
    v, f = synthetic("bumpy", 3)
    cm = cube_map(v, f, center=(1, 2, 3), edge=4)
    assert np.allclose(cm.origin, [-1, 0, 1]) and cm.edge == 4
    with pytest.raises(meccano.MeccanoError, match="point 1 is not on the cube boundary"):
        cm.pi(np.array([[-1.0, 0.5, 2.0], [1.0, 2.0, 3.0]]))


def test_bad_surfaces_raise_typed_errors():
    v, f = synthetic("bumpy", 2)
    with pytest.raises(meccano.MeccanoError, match="not closed"):
        cube_map(v, f[:-1])
    with pytest.raises(meccano.MeccanoError, match="inward"):
        cube_map(v, f[:, [0, 2, 1]])
    with pytest.raises(meccano.MeccanoError, match="refers to vertex"):
        cube_map(v, np.vstack([f, [[0, 1, len(v)]]]))


def test_cli_writes_png_and_json(tmp_path, capsys):
    import json

    from meccano.cli import main

    png = tmp_path / "fandisk.png"
    assert main(["param", str(DATA / "fandisk.obj"), "--png", str(png), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["bijective"] and len(rep["distortion"]["patches"]) == 6
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


from hypothesis import given, settings, strategies as st


@settings(max_examples=6, deadline=None)
@given(st.sampled_from(["bumpy", "dumbbell", "ctube", "ellipsoid"]),
       st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: sum(x * x for x in q) > 0.1))
def test_bijective_under_any_rotation(name, quat):
    # The input's orientation must not matter: rotate the surface, the map stays one-to-one.
    w, x, y, z = np.array(quat) / np.linalg.norm(quat)
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    v, f = synthetic(name, 3)
    cm = cube_map(v @ r.T, f)
    assert cm.is_bijective()
    back, _ = cm.pi(cm.vertex_cube_points)
    assert np.max(np.linalg.norm(back - v @ r.T, axis=1)) <= 1e-9 * np.linalg.norm(np.ptp(v, axis=0))
