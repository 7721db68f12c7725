"""The heat problems: source f, boundary values g, initial values, and the exact solution where
there is one. Everything works in the solid's normalised frame (:class:`Frame`): origin at the
bounding-box centre, unit = half the longest bounding-box side, so the solid fits [-1, 1]^3 (the
domain of ALBERTA's and AMDiS's heat demo) and a model's units and position do not change the
result. Diffusion k = 1 in that frame; time is not rescaled."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._core import MeccanoError


class HeatProblemError(MeccanoError):
    """A heat problem's parameters are unusable (a source centre outside the solid, ...)."""


@dataclass(frozen=True)
class Frame:
    """x_normalised = (x - origin) / unit."""

    origin: np.ndarray
    unit: float

    @classmethod
    def of(cls, points) -> "Frame":
        p = np.asarray(points, dtype=np.float64)
        lo, hi = p.min(axis=0), p.max(axis=0)
        unit = 0.5 * float((hi - lo).max())
        if not unit > 0:
            raise HeatProblemError("the mesh has no extent (all points coincide)")
        return cls(0.5 * (lo + hi), unit)

    def to_local(self, x):
        return (np.asarray(x, dtype=np.float64) - self.origin) / self.unit

    def to_physical(self, xi):
        return np.asarray(xi, dtype=np.float64) * self.unit + self.origin


_NORMS = {"x": None, "xx": None}


def squared_distance(x, c) -> np.ndarray:
    """|x - c|^2 for every row of x, as |x|^2 - 2 x.c + |c|^2 with |x|^2 kept for the last x
    (the quadrature points of a mesh come back every step; in place, few large temporaries)."""
    if _NORMS["x"] is not x:
        _NORMS["x"], _NORMS["xx"] = x, np.einsum("ij,ij->i", x, x)
    c = np.asarray(c, dtype=np.float64)
    r2 = x @ c
    r2 *= -2.0
    r2 += _NORMS["xx"]
    r2 += float(c @ c)
    np.maximum(r2, 0.0, out=r2)
    return r2


class Problem:
    """Interface: ``source(x, t)`` at points (N by 3, normalised), ``boundary(x, t)`` (g),
    ``initial(x)``; ``exact``/``exact_gradient`` when known (``has_exact``)."""

    name = "problem"
    has_exact = False
    k = 1.0

    def initial(self, x):
        return np.zeros(len(x))

    def boundary(self, x, t):
        return np.zeros(len(x))

    def describe(self) -> dict:
        return {"name": self.name}


class Manufactured(Problem):
    """u = sin(pi t) exp(-10 |x - c|^2) (ALBERTA's and AMDiS's heat demo), c the frame's origin
    by default; f = u_t - Laplace u, g = u."""

    name = "manufactured"
    has_exact = True

    def __init__(self, centre=(0.0, 0.0, 0.0), a: float = 10.0):
        self.c = np.asarray(centre, dtype=np.float64)
        self.a = float(a)
        self._last = None

    def _e(self, x):
        # The same quadrature points come back for the source, the boundary and the error of
        # a step: keep the last evaluation.
        if self._last is not None and self._last[0] is x:
            return self._last[1], self._last[2]
        r2 = squared_distance(x, self.c)
        e = np.exp(-self.a * r2)
        self._last = (x, r2, e)
        return r2, e

    def exact(self, x, t):
        return np.sin(np.pi * t) * self._e(x)[1]

    def exact_gradient(self, x, t):
        _, e = self._e(x)
        return (-2.0 * self.a * np.sin(np.pi * t) * e)[:, None] * (x - self.c)

    def source(self, x, t):
        r2, e = self._e(x)
        lap = (4.0 * self.a ** 2 * r2 - 6.0 * self.a) * e
        return np.pi * np.cos(np.pi * t) * e - np.sin(np.pi * t) * lap

    def boundary(self, x, t):
        return self.exact(x, t)

    def initial(self, x):
        return self.exact(x, 0.0)

    def describe(self):
        return {"name": self.name, "u": "sin(pi t) exp(-10 |x - c|^2)", "centre": self.c.tolist()}


class BoxEigenfunction(Problem):
    """u = exp(-lambda t) prod sin(n pi (x_i - lo_i) / L_i) on a box [lo, hi] (normalised frame),
    lambda = pi^2 n^2 sum 1 / L_i^2, f = 0, g = 0."""

    name = "eigenfunction"
    has_exact = True

    def __init__(self, lo, hi, n: int = 1):
        self.lo, self.hi, self.n = np.asarray(lo, float), np.asarray(hi, float), int(n)
        self.length = self.hi - self.lo
        self.rate = float(np.pi ** 2 * self.n ** 2 * (1.0 / self.length ** 2).sum())

    def _s(self, x):
        return np.sin(self.n * np.pi * (x - self.lo) / self.length)

    def initial(self, x):
        return self._s(x).prod(axis=1)

    def exact(self, x, t):
        return np.exp(-self.rate * t) * self.initial(x)

    def exact_gradient(self, x, t):
        s = self._s(x)
        c = np.cos(self.n * np.pi * (x - self.lo) / self.length) * self.n * np.pi / self.length
        g = np.stack([c[:, 0] * s[:, 1] * s[:, 2], s[:, 0] * c[:, 1] * s[:, 2], s[:, 0] * s[:, 1] * c[:, 2]], axis=1)
        return np.exp(-self.rate * t) * g

    def source(self, x, t):
        return np.zeros(len(x))


class SteadySines(Problem):
    """The steady problem -Laplace u = f on [-1, 1]^3, u = prod sin(pi (x_i + 1) / 2) (u = 0 on
    the boundary; f = 3 pi^2 / 4 u, constant in time; the run starts from 0 and backward Euler
    with long steps converges to the FE solution). It has no time error once converged, so
    eta_space over the error is the space estimator's own effectivity: the problem its constant
    is derived from (:data:`.estimator.KUHN_SPACE_CONSTANT`)."""

    name = "steady-sines"
    has_exact = True

    def _s(self, x):
        return np.sin(np.pi * (x + 1.0) / 2.0)

    def exact(self, x, t):
        return self._s(x).prod(axis=1)

    def exact_gradient(self, x, t):
        s = self._s(x)
        c = np.cos(np.pi * (x + 1.0) / 2.0) * np.pi / 2.0
        return np.stack([c[:, 0] * s[:, 1] * s[:, 2], s[:, 0] * c[:, 1] * s[:, 2], s[:, 0] * s[:, 1] * c[:, 2]], axis=1)

    def source(self, x, t):
        return 0.75 * np.pi ** 2 * self.exact(x, t)


class SteadyPeak(Problem):
    """The steady problem -Laplace u = f on [-1, 1]^3 with u = (1 - x^2)(1 - y^2)(1 - z^2) e^(2x)
    (off-centre, skewed, polynomial times exponential; u = 0 on the boundary): a second check of
    the space constant on a solution of another shape."""

    name = "steady-peak"
    has_exact = True

    def exact(self, x, t):
        return (1 - x[:, 0] ** 2) * (1 - x[:, 1] ** 2) * (1 - x[:, 2] ** 2) * np.exp(2 * x[:, 0])

    def exact_gradient(self, x, t):
        a, b, c = 1 - x[:, 0] ** 2, 1 - x[:, 1] ** 2, 1 - x[:, 2] ** 2
        e = np.exp(2 * x[:, 0])
        return np.stack([2 * (a - x[:, 0]) * e * b * c, -2 * x[:, 1] * a * e * c, -2 * x[:, 2] * a * e * b], axis=1)

    def source(self, x, t):
        a, b, c = 1 - x[:, 0] ** 2, 1 - x[:, 1] ** 2, 1 - x[:, 2] ** 2
        e = np.exp(2 * x[:, 0])
        # (a e)'' = (4 a - 8 x - 2) e
        return -((4 * a - 8 * x[:, 0] - 2) * e * b * c - 2 * a * e * c - 2 * a * e * b)


class MovingSource(Problem):
    """f = A exp(-|x - c(t)|^2 / s^2), c(t) = c0 + R (cos(w t) e1 + sin(w t) e2), u = 0 on the
    boundary and at t = 0 (the paper's problem). ``axis`` is the circle's normal (e1, e2 span the
    plane)."""

    name = "moving-source"

    def __init__(self, centre, radius: float, width: float, amplitude: float, omega: float, axis):
        self.c0 = np.asarray(centre, dtype=np.float64)
        self.radius, self.width, self.amplitude, self.omega = float(radius), float(width), float(amplitude), float(omega)
        n = np.asarray(axis, dtype=np.float64)
        self.axis = n / np.linalg.norm(n)
        helper = np.eye(3)[int(np.argmin(np.abs(self.axis)))]
        self.e1 = np.cross(self.axis, helper)
        self.e1 /= np.linalg.norm(self.e1)
        self.e2 = np.cross(self.axis, self.e1)

    def centre_at(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        return self.c0 + self.radius * (np.cos(self.omega * t)[:, None] * self.e1 + np.sin(self.omega * t)[:, None] * self.e2)

    def source(self, x, t):
        r2 = squared_distance(x, self.centre_at(t)[0])
        r2 *= -1.0 / self.width ** 2
        np.exp(r2, out=r2)
        r2 *= self.amplitude
        return r2

    def describe(self):
        return {"name": self.name, "centre": self.c0.tolist(), "radius": self.radius, "width": self.width,
                "amplitude": self.amplitude, "omega": self.omega, "axis": self.axis.tolist()}


class _Locator:
    """Point location and depth (distance to the boundary nodes) in a tetrahedral mesh."""

    def __init__(self, points, tets, boundary):
        from scipy.spatial import cKDTree

        self.p, self.t = np.asarray(points), np.asarray(tets)
        self.cent = self.p[self.t].mean(axis=1)
        self.tree = cKDTree(self.cent)
        self.btree = cKDTree(self.p[np.asarray(boundary, bool)])

    def inside(self, x, k: int = 24):
        x = np.atleast_2d(x)
        _, idx = self.tree.query(x, k=min(k, len(self.t)))
        ok = np.zeros(len(x), dtype=bool)
        for j in range(idx.shape[1]):
            v = self.p[self.t[idx[:, j]]]
            T = np.stack([v[:, 1] - v[:, 0], v[:, 2] - v[:, 0], v[:, 3] - v[:, 0]], axis=2)
            lam = np.linalg.solve(T, (x - v[:, 0])[:, :, None])[:, :, 0]
            ok |= (lam >= -1e-12).all(axis=1) & (lam.sum(axis=1) <= 1 + 1e-12)
        return ok

    def depth(self, x):
        return self.btree.query(np.atleast_2d(x))[0]


def choose_circle(points, tets, boundary, width: float, margin: float, samples: int = 64):
    """The source's circle from the solid's geometry (normalised frame): the centre is the
    deepest element centroid (farthest from the boundary nodes); of the three axis directions
    as the circle's normal, the one admitting the largest radius R (up to 3 widths) with every
    point of the circle inside the solid and at least ``margin`` from its boundary. Returns
    (centre, radius, axis); raises HeatProblemError if no circle of at least one width fits."""
    loc = _Locator(points, tets, boundary)
    depth = loc.depth(loc.cent)
    order = np.argsort(-depth)[:64]
    best = (None, 0.0, None)
    angles = np.linspace(0, 2 * np.pi, samples, endpoint=False)
    for c in loc.cent[order]:
        for ax in range(3):
            e1, e2 = np.eye(3)[(ax + 1) % 3], np.eye(3)[(ax + 2) % 3]
            for r in np.linspace(3 * width, width, 9):
                if r <= best[1]:
                    break
                circ = c + r * (np.cos(angles)[:, None] * e1 + np.sin(angles)[:, None] * e2)
                if loc.inside(circ).all() and (loc.depth(circ) >= margin).all():
                    best = (c, float(r), np.eye(3)[ax])
                    break
    if best[0] is None:
        raise HeatProblemError(
            f"no circle of radius >= {width:.3g} (one source width, normalised units) fits inside the solid at "
            f"distance >= {margin:.3g} from its boundary: give --source-centre/--source-radius or a smaller --source-width")
    return best


def check_circle(problem: MovingSource, points, tets, boundary, margin: float, samples: int = 64):
    """HeatProblemError if the source's circle leaves the solid (or comes closer than margin)."""
    loc = _Locator(points, tets, boundary)
    t = np.linspace(0, 2 * np.pi / max(abs(problem.omega), 1e-300), samples, endpoint=False)
    circ = problem.centre_at(t)
    inside = loc.inside(circ)
    if not inside.all():
        bad = circ[~inside][0]
        raise HeatProblemError(f"the source centre leaves the solid: point {bad.round(4).tolist()} of its circle "
                               f"(normalised frame) lies outside the mesh")
    d = loc.depth(circ)
    if (d < margin).any():
        raise HeatProblemError(f"the source circle comes within {d.min():.3g} of the boundary (normalised units); "
                               f"it must stay >= {margin:.3g} (2 source widths) inside")
