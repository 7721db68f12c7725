"""The mesh does not depend on the solid's position or units: a bundled surface moved far from
the origin (survey coordinates) or given in other units meshes to the same elements with the
same quality, up to the similarity."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import meccano
from meccano.surface import read_surface_arrays

SPOT = Path(__file__).resolve().parent.parent / "data" / "surfaces" / "spot.obj"
SHIFT = np.array([1e7, -3e6, 5e6])


@pytest.fixture(scope="module")
def spot():
    v, f, _ = read_surface_arrays(SPOT)
    # Moving a point to 1e7 rounds it to 2^-29; on a 2^-28 grid the move itself is exact, so
    # the moved copy is the same solid, not one perturbed by the move's rounding.
    grid = 2.0 ** -28
    return np.round(v / grid) * grid, f


@pytest.fixture(scope="module")
def original(spot):
    v, f = spot
    return meccano.mesh(v, f)


@pytest.mark.parametrize("label, scale, shift", [
    ("moved by (1e7, -3e6, 5e6)", 1.0, SHIFT),
    ("in micro-units (x 1e-6)", 1e-6, 0.0),
    ("in mega-units (x 1e6)", 1e6, 0.0),
    ("moved and scaled", 1e3, SHIFT),
])
def test_a_similar_copy_gives_the_same_mesh(spot, original, label, scale, shift):
    v, f = spot
    res = meccano.mesh(v * scale + shift, f)
    assert len(res.tets) == len(original.tets), label
    np.testing.assert_array_equal(res.tets, original.tets)
    # q1, q2 in [0, 1]; q3 in degrees. The moved copy's output coordinates are rounded at 1e7.
    dq = np.abs(res.quality - original.quality).max(axis=0)
    assert dq[0] <= 1e-6 and dq[1] <= 1e-6 and dq[2] <= 1e-6 * 180, (label, dq)
    diag = np.linalg.norm(v.max(0) - v.min(0))
    assert np.abs((res.points - shift) / scale - original.points).max() <= 1e-6 * diag
    assert np.abs((res.parametric - shift) / scale - original.parametric).max() <= 1e-6 * diag
    assert res.report["hausdorff_rel"] == pytest.approx(original.report["hausdorff_rel"], rel=1e-6)
    assert res.stats["eps"] == pytest.approx(original.stats["eps"] * scale ** 3, rel=1e-9)


def test_the_unrounded_scan_far_from_the_origin_meshes(spot):
    """The bundled file itself moved to 1e7 (every coordinate rounded by the move) meshes: no
    point lost off the cube boundary, a valid mesh of the moved solid."""
    v, f, _ = read_surface_arrays(SPOT)
    res = meccano.mesh(v + SHIFT, f)
    assert res.report["inverted"] == 0
    assert np.allclose(res.points.mean(0), v.mean(0) + SHIFT, atol=0.5)
    assert res.quality[:, 0].min() > 0.05


DATA = SPOT.parent


def _on_grid(name):
    v, f, _ = read_surface_arrays(DATA / f"{name}.obj")
    grid = 2.0 ** -28
    return np.round(v / grid) * grid, f


def test_fandisk_moved_and_scaled_gives_the_same_mesh():
    """A second bundled solid, with sharp creases: moved to 1e7 and in mega-units at once."""
    v, f = _on_grid("fandisk")
    original = meccano.mesh(v, f)
    res = meccano.mesh(v * 1e6 + SHIFT, f)
    assert len(res.tets) == len(original.tets)
    dq = np.abs(res.quality - original.quality).max(axis=0)
    assert dq[0] <= 1e-6 and dq[1] <= 1e-6, dq


@pytest.mark.parametrize("name, error", [("stanford-bunny", "OpenSurfaceError"), ("cow", "NonManifoldSurfaceError")])
@pytest.mark.parametrize("scale, shift", [(1e-6, 0.0), (1e6, 0.0), (1.0, SHIFT)])
def test_a_refused_bundled_surface_is_refused_alike_at_any_scale_and_place(name, error, scale, shift):
    v, f = _on_grid(name)
    with pytest.raises(meccano.MeccanoError) as e:
        meccano.check_surface(v * scale + shift, f)
    assert type(e.value).__name__ == error, e.value


@pytest.mark.parametrize("scale, shift", [(1e-6, 0.0), (1e6, 0.0), (1.0, SHIFT)])
def test_the_rocker_arm_is_a_valid_genus_one_solid_at_any_scale_and_place(scale, shift):
    v, f = _on_grid("rocker-arm")
    surf = meccano.check_surface(v * scale + shift, f)
    assert surf.valid and surf.genus == 1


def test_a_curved_torus_meshes_alike_with_its_automatic_polycube_moved_and_scaled():
    """Genus 1: the automatic polycube is built, and the solid meshed turned to it, in the solid's
    own frame, so a moved or rescaled copy gets the same polycube and the same mesh."""
    from meccano.testing import toroid_torus

    v, f, _ = toroid_torus(6)
    grid = 2.0 ** -28
    v = np.round(v / grid) * grid
    original = meccano.mesh(v, f, min_level=3)
    assert original.report["polycube"]["automatic"]
    for scale, shift in [(1e6, 0.0), (1.0, SHIFT), (1e-6, 0.0)]:
        res = meccano.mesh(v * scale + shift, f, min_level=3)
        assert len(res.tets) == len(original.tets)
        dq = np.abs(res.quality - original.quality).max(axis=0)
        assert dq[0] <= 1e-6 and dq[1] <= 1e-6, (scale, dq)
        assert np.allclose((res.points - shift) / scale, original.points, atol=1e-6 * np.ptp(v))
