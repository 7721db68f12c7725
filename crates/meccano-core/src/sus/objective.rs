//! The regularised node objectives of simultaneous untangling and smoothing (Escobar et al.
//! 2003): for a free node x, K*(x) = sum over the tetrahedra T around x of a distortion
//! eta*_T(x), in which det S is replaced by h(sigma) = (sigma + sqrt(sigma^2 + 4 delta^2)) / 2.
//! h > 0 everywhere, so K* is finite and smooth on all of R^3 even when tetrahedra are inverted;
//! with delta = 0 it is the plain barrier objective (infinite once a tetrahedron flips).
//!
//! Both distortions are written so that, at delta = 0 and for a valid tetrahedron, they are the
//! reciprocal of the paper's quality:
//! - mean ratio: eta* = |S|^2 / (3 h^(2/3)) = 1 / q1,
//! - condition number: kappa* = |S| |cof S| / (3 h) = 1 / q2 (|S^-1| = |cof S| / sigma).
//!
//! S is the weighted Jacobian of `geometry::quality::weighted_jacobian`. Its derivative with
//! respect to the first vertex is read off the same function (S is affine in every vertex), so
//! this module adds only the calculus, not another definition of the metric.

use crate::geometry::quality::weighted_jacobian;
use crate::geometry::{cross, dot, Point3};

/// Which algebraic quality the optimiser improves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// eta = |S|^2 / (3 sigma^(2/3)), the reciprocal of q1.
    MeanRatio,
    /// kappa = |S| |S^-1| / 3, the reciprocal of q2.
    ConditionNumber,
}

pub type Vec3 = [f64; 3];
pub type Mat3 = [[f64; 3]; 3];

/// Value, gradient and Hessian of a function of one 3-D point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Local3 {
    pub value: f64,
    pub grad: Vec3,
    pub hess: Mat3,
}

impl Local3 {
    pub const ZERO: Local3 = Local3 { value: 0.0, grad: [0.0; 3], hess: [[0.0; 3]; 3] };

    fn add(&mut self, o: &Local3) {
        self.value += o.value;
        for i in 0..3 {
            self.grad[i] += o.grad[i];
            for j in 0..3 {
                self.hess[i][j] += o.hess[i][j];
            }
        }
    }
}

/// h(sigma) and its first two derivatives, for delta >= 0.
/// Returns None when delta = 0 and sigma <= 0: the barrier is infinite there.
#[inline]
pub fn regularised_det(sigma: f64, delta: f64) -> Option<(f64, f64, f64)> {
    if delta == 0.0 {
        return (sigma > 0.0).then_some((sigma, 1.0, 0.0));
    }
    let d2 = 4.0 * delta * delta;
    let r = (sigma * sigma + d2).sqrt();
    // For sigma <= 0 the textbook form cancels; 2 delta^2 / (r - sigma) is the same number.
    let h = if sigma > 0.0 { 0.5 * (sigma + r) } else { 0.5 * d2 / (r - sigma) };
    Some((h, h / r, 0.5 * d2 / (r * r * r)))
}

/// The derivative of S with respect to vertex 0 is dS = -dx g^T; g is S of the tetrahedron
/// (-e_x, 0, 0, 0) read off its first row.
#[inline]
fn first_vertex_weights() -> Vec3 {
    let s = weighted_jacobian(&[[-1.0, 0.0, 0.0], [0.0; 3], [0.0; 3], [0.0; 3]]);
    [s[0][0], s[1][0], s[2][0]]
}

/// [a]_x, the matrix of v -> a x v.
#[inline]
fn cross_matrix(a: Vec3) -> Mat3 {
    [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]
}

/// Per-tetrahedron distortion and its derivatives with respect to the first vertex.
///
/// Inputs:
///   p      4 points; p[0] is the free vertex (reorder the tetrahedron by an even permutation
///          so the sign of sigma is kept)
///   delta  regularisation (>= 0), in the units of sigma
/// Output: value (1/q at delta = 0), gradient (3) and Hessian (3 by 3) with respect to p[0];
///   None if delta = 0 and the tetrahedron is flat or inverted.
pub fn tet_distortion(metric: Metric, p: &[Point3; 4], delta: f64) -> Option<Local3> {
    let s = weighted_jacobian(p);
    let g = first_vertex_weights();
    let cof = [cross(s[1], s[2]), cross(s[2], s[0]), cross(s[0], s[1])];
    let sigma = dot(s[0], cof[0]);
    let (h, h1, h2) = regularised_det(sigma, delta)?;
    // S(x) = S - x g^T, so grad |S|^2 = -2 S g, hess |S|^2 = 2 |g|^2 I, grad sigma = -cof(S) g.
    let fro2 = dot(s[0], s[0]) + dot(s[1], s[1]) + dot(s[2], s[2]);
    let mut dfro = [0.0; 3];
    let mut dsig = [0.0; 3];
    for k in 0..3 {
        dfro[k] = -2.0 * (s[0][k] * g[0] + s[1][k] * g[1] + s[2][k] * g[2]);
        dsig[k] = -(cof[0][k] * g[0] + cof[1][k] * g[1] + cof[2][k] * g[2]);
    }
    let g2 = dot(g, g);

    // Both distortions are A(x) phi(sigma(x)) / 3: (A, phi) = (|S|^2, h^-2/3) or (|S||cof S|, 1/h).
    let (a, da, dda, phi, phi1, phi2) = match metric {
        Metric::MeanRatio => {
            let mut dda = [[0.0; 3]; 3];
            (0..3).for_each(|i| dda[i][i] = 2.0 * g2);
            let c = crate::geometry::cbrt(h);
            let u = 1.0 / (c * c);
            let u1 = -2.0 / 3.0 * u / h * h1;
            let u2 = 10.0 / 9.0 * u / (h * h) * h1 * h1 - 2.0 / 3.0 * u / h * h2;
            (fro2, dfro, dda, u, u1, u2)
        }
        Metric::ConditionNumber => {
            // Each cofactor column is affine in x: c_j(x) = c_j + M_j x,
            // M_j = g_{j+1} [s_{j+2}]_x - g_{j+2} [s_{j+1}]_x.
            let mut cof2 = 0.0;
            let mut dcof = [0.0; 3];
            let mut ddcof = [[0.0; 3]; 3];
            for j in 0..3 {
                let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
                let a1 = cross_matrix(s[j2]);
                let a2 = cross_matrix(s[j1]);
                let mut m = [[0.0; 3]; 3];
                for r in 0..3 {
                    for c in 0..3 {
                        m[r][c] = g[j1] * a1[r][c] - g[j2] * a2[r][c];
                    }
                }
                cof2 += dot(cof[j], cof[j]);
                for c in 0..3 {
                    dcof[c] += 2.0 * (0..3).map(|r| m[r][c] * cof[j][r]).sum::<f64>();
                    for d in 0..3 {
                        ddcof[c][d] += 2.0 * (0..3).map(|r| m[r][c] * m[r][d]).sum::<f64>();
                    }
                }
            }
            // A = sqrt(P), P = |S|^2 |cof S|^2.
            let pp = fro2 * cof2;
            let a = pp.sqrt();
            if !(a > 0.0) {
                return None;
            }
            let mut dp = [0.0; 3];
            for k in 0..3 {
                dp[k] = cof2 * dfro[k] + fro2 * dcof[k];
            }
            let mut dda = [[0.0; 3]; 3];
            let mut da = [0.0; 3];
            for i in 0..3 {
                da[i] = dp[i] / (2.0 * a);
                for j in 0..3 {
                    let ddfro = if i == j { 2.0 * g2 } else { 0.0 };
                    let ddp = cof2 * ddfro + fro2 * ddcof[i][j] + dfro[i] * dcof[j] + dcof[i] * dfro[j];
                    dda[i][j] = ddp / (2.0 * a) - dp[i] * dp[j] / (4.0 * a * pp);
                }
            }
            let w = 1.0 / h;
            (a, da, dda, w, -h1 * w * w, 2.0 * h1 * h1 * w * w * w - h2 * w * w)
        }
    };

    let mut out = Local3 { value: a * phi / 3.0, grad: [0.0; 3], hess: [[0.0; 3]; 3] };
    for i in 0..3 {
        out.grad[i] = (phi * da[i] + a * phi1 * dsig[i]) / 3.0;
        for j in 0..3 {
            out.hess[i][j] =
                (phi * dda[i][j] + phi1 * (da[i] * dsig[j] + dsig[i] * da[j]) + a * phi2 * dsig[i] * dsig[j]) / 3.0;
        }
    }
    if !(out.value.is_finite() && out.grad.iter().all(|v| v.is_finite())) {
        return None;
    }
    Some(out)
}

/// Value only (for line searches): the same as `tet_distortion(..).value`, cheaper.
pub fn tet_distortion_value(metric: Metric, p: &[Point3; 4], delta: f64) -> Option<f64> {
    let s = weighted_jacobian(p);
    let c0 = cross(s[1], s[2]);
    let sigma = dot(s[0], c0);
    let (h, _, _) = regularised_det(sigma, delta)?;
    let fro2 = dot(s[0], s[0]) + dot(s[1], s[1]) + dot(s[2], s[2]);
    let v = match metric {
        Metric::MeanRatio => {
            let c = crate::geometry::cbrt(h);
            fro2 / (3.0 * c * c)
        }
        Metric::ConditionNumber => {
            let c1 = cross(s[2], s[0]);
            let c2 = cross(s[0], s[1]);
            let cof2 = dot(c0, c0) + dot(c1, c1) + dot(c2, c2);
            (fro2 * cof2).sqrt() / (3.0 * h)
        }
    };
    v.is_finite().then_some(v)
}

/// The other three vertices of a tetrahedron, ordered so that (node, a, b, c) is an even
/// permutation of the tetrahedron and keeps its orientation.
#[inline]
pub fn opposite_even(t: &[u32; 4], local: usize) -> [u32; 3] {
    match local {
        0 => [t[1], t[2], t[3]],
        1 => [t[0], t[3], t[2]],
        2 => [t[3], t[0], t[1]],
        _ => [t[2], t[1], t[0]],
    }
}

/// Node objective K*(x) = sum over the node's tetrahedra of eta*^p, with derivatives.
/// (The 2003 paper's p-norm (sum eta*^p)^(1/p) has the same minimisers; p > 1 weights the worst
/// tetrahedra more.)
///
/// Inputs:
///   x         position of the free node
///   opposite  for each tetrahedron around the node, its other three vertices (`opposite_even`)
///   points    all points (#P), read for the other vertices
///   delta     regularisation
///   power     p >= 1
/// Output: K*, its gradient and Hessian; None if some term is infinite (delta = 0 and a
///   tetrahedron is flat or inverted at x).
pub fn node_objective(metric: Metric, x: Point3, opposite: &[[u32; 3]], points: &[Point3], delta: f64, power: f64) -> Option<Local3> {
    node_objective_and_worst(metric, x, opposite, points, delta, power).map(|(k, _)| k)
}

/// [`node_objective`] and the largest single-tetrahedron distortion eta* at x, from one pass
/// over the tetrahedra (eta* as `tet_distortion` rounds it; [`node_objective_value`]'s may
/// differ in the last bit).
pub fn node_objective_and_worst(metric: Metric, x: Point3, opposite: &[[u32; 3]], points: &[Point3], delta: f64, power: f64) -> Option<(Local3, f64)> {
    let mut k = Local3::ZERO;
    let mut worst: f64 = 0.0;
    for o in opposite {
        let p = [x, points[o[0] as usize], points[o[1] as usize], points[o[2] as usize]];
        let t = tet_distortion(metric, &p, delta)?;
        worst = worst.max(t.value);
        if power == 1.0 {
            k.add(&t);
            continue;
        }
        // d(e^p) = p e^(p-1) de; d2(e^p) = p e^(p-1) d2e + p (p-1) e^(p-2) de de^T.
        let c1 = power * t.value.powf(power - 1.0);
        let c2 = power * (power - 1.0) * t.value.powf(power - 2.0);
        let mut u = Local3 { value: t.value.powf(power), grad: [0.0; 3], hess: [[0.0; 3]; 3] };
        for i in 0..3 {
            u.grad[i] = c1 * t.grad[i];
            for j in 0..3 {
                u.hess[i][j] = c1 * t.hess[i][j] + c2 * t.grad[i] * t.grad[j];
            }
        }
        k.add(&u);
    }
    Some((k, worst))
}

/// K*(x) (as in `node_objective`) and the largest single-tetrahedron distortion eta* (at
/// delta = 0 that is 1 / the worst local q).
pub fn node_objective_value(metric: Metric, x: Point3, opposite: &[[u32; 3]], points: &[Point3], delta: f64, power: f64) -> Option<(f64, f64)> {
    let mut sum = 0.0;
    let mut worst: f64 = 0.0;
    for o in opposite {
        let p = [x, points[o[0] as usize], points[o[1] as usize], points[o[2] as usize]];
        let v = tet_distortion_value(metric, &p, delta)?;
        sum += if power == 1.0 { v } else { v.powf(power) };
        worst = worst.max(v);
    }
    Some((sum, worst))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::quality::{sigma, tet_quality};
    use proptest::prelude::*;

    fn numeric_grad(metric: Metric, p: &[Point3; 4], delta: f64, step: f64) -> (Vec3, Mat3) {
        let mut g = [0.0; 3];
        let mut h = [[0.0; 3]; 3];
        for k in 0..3 {
            let mut a = *p;
            let mut b = *p;
            a[0][k] += step;
            b[0][k] -= step;
            let fa = tet_distortion(metric, &a, delta).unwrap();
            let fb = tet_distortion(metric, &b, delta).unwrap();
            g[k] = (fa.value - fb.value) / (2.0 * step);
            for j in 0..3 {
                h[j][k] = (fa.grad[j] - fb.grad[j]) / (2.0 * step);
            }
        }
        (g, h)
    }

    /// Alternate corners of the unit cube: a regular tetrahedron with edge sqrt 2.
    fn regular() -> [Point3; 4] {
        [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 1.0], [1.0, 0.0, 1.0]]
    }

    #[test]
    fn reciprocal_of_paper_quality_at_zero_delta() {
        let p = [[0.1, -0.2, 0.05], [1.0, 0.1, 0.0], [0.4, 0.9, 0.2], [0.3, 0.2, 0.8]];
        let (q, inv) = tet_quality(&p);
        assert!(!inv);
        let eta = tet_distortion(Metric::MeanRatio, &p, 0.0).unwrap().value;
        let kap = tet_distortion(Metric::ConditionNumber, &p, 0.0).unwrap().value;
        assert!((eta * q.q1 - 1.0).abs() < 1e-12);
        assert!((kap * q.q2 - 1.0).abs() < 1e-12);
        let r = tet_distortion(Metric::MeanRatio, &regular(), 0.0).unwrap();
        assert!((r.value - 1.0).abs() < 1e-12);
        // The regular tetrahedron is the minimiser: zero gradient there.
        assert!(r.grad.iter().all(|g| g.abs() < 1e-12), "{:?}", r.grad);
    }

    #[test]
    fn barrier_at_zero_delta_and_finite_with_delta() {
        let mut p = regular();
        let orig = p[0];
        // Reflect the free vertex through the centroid of the opposite face: inverted.
        p[0] = std::array::from_fn(|k| 2.0 * (p[1][k] + p[2][k] + p[3][k]) / 3.0 - orig[k]);
        assert!(sigma(&p) < 0.0);
        for m in [Metric::MeanRatio, Metric::ConditionNumber] {
            assert!(tet_distortion(m, &p, 0.0).is_none());
            assert!(tet_distortion_value(m, &p, 0.0).is_none());
            let v = tet_distortion(m, &p, 0.05).unwrap();
            assert!(v.value.is_finite() && v.value > 0.0);
            // Moving the vertex back towards validity lowers the regularised distortion.
            let back: f64 = (0..3).map(|k| v.grad[k] * (orig[k] - p[0][k])).sum();
            assert!(back < 0.0, "{m:?} {:?}", v.grad);
        }
    }

    #[test]
    fn regularised_det_is_stable_and_monotone() {
        let d = 1e-3;
        let mut prev = 0.0;
        for i in -50..=50 {
            let s = i as f64 * 0.1;
            let (h, h1, h2) = regularised_det(s, d).unwrap();
            assert!(h > 0.0 && h > prev && h1 > 0.0 && h2 > 0.0);
            let exact = 0.5 * (s + (s * s + 4.0 * d * d).sqrt());
            assert!((h - exact).abs() <= 1e-12 * exact.max(1e-9) || s < 0.0);
            prev = h;
        }
        // Far on the negative side the naive formula is 0; the stable one is delta^2 / |sigma|.
        let (h, _, _) = regularised_det(-1e6, 1e-6).unwrap();
        assert!((h - 1e-18).abs() < 1e-24, "{h}");
    }

    #[test]
    fn opposite_even_keeps_orientation() {
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let t = [0u32, 1, 2, 3];
        for k in 0..4 {
            let o = opposite_even(&t, k);
            let q = [p[k], p[o[0] as usize], p[o[1] as usize], p[o[2] as usize]];
            assert!(sigma(&q) > 0.0, "local {k}");
        }
    }

    #[test]
    fn node_objective_power_matches_central_differences() {
        // A node inside four tetrahedra on a twisted base.
        let points = vec![[0.1, 0.05, 0.2], [1.0, 0.0, 0.0], [0.0, 1.1, 0.0], [-1.0, -0.9, 0.1], [0.1, 0.2, 1.0], [0.0, 0.1, -1.0]];
        let tets = [[0u32, 1, 2, 4], [0, 2, 3, 4], [0, 3, 1, 4], [0, 2, 1, 5]];
        let opposite: Vec<[u32; 3]> = tets.iter().map(|t| opposite_even(t, 0)).collect();
        for (power, delta) in [(1.0, 0.0), (2.0, 0.0), (3.5, 0.1)] {
            let x = points[0];
            let k = node_objective(Metric::MeanRatio, x, &opposite, &points, delta, power).unwrap();
            let (v, worst) = node_objective_value(Metric::MeanRatio, x, &opposite, &points, delta, power).unwrap();
            assert!((v - k.value).abs() < 1e-12 * v);
            assert!(worst.powf(power) <= v && v <= 4.0 * worst.powf(power));
            // The fused pass (the smoothing's floor from the first Newton evaluation): the same
            // objective bit for bit, the same worst term to rounding.
            let (kw, worst_fused) = node_objective_and_worst(Metric::MeanRatio, x, &opposite, &points, delta, power).unwrap();
            assert_eq!((kw.value, kw.grad, kw.hess), (k.value, k.grad, k.hess));
            assert!((worst_fused - worst).abs() < 1e-14 * worst, "{worst_fused} against {worst}");
            let step = 1e-6;
            for i in 0..3 {
                let (mut a, mut b) = (x, x);
                a[i] += step;
                b[i] -= step;
                let fa = node_objective(Metric::MeanRatio, a, &opposite, &points, delta, power).unwrap();
                let fb = node_objective(Metric::MeanRatio, b, &opposite, &points, delta, power).unwrap();
                let scale = k.grad.iter().map(|g| g.abs()).fold(1.0, f64::max);
                assert!(((fa.value - fb.value) / (2.0 * step) - k.grad[i]).abs() < 1e-5 * scale, "p={power} grad {i}");
                for j in 0..3 {
                    let hs = k.hess.iter().flatten().map(|h| h.abs()).fold(1.0, f64::max);
                    assert!(((fa.grad[j] - fb.grad[j]) / (2.0 * step) - k.hess[j][i]).abs() < 1e-4 * hs, "p={power} hess {i}{j}");
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn analytic_derivatives_match_central_differences(
            pts in proptest::array::uniform4(proptest::array::uniform3(-1.0f64..1.0)),
            delta in prop_oneof![Just(0.0), 1e-3f64..0.5],
            cond in any::<bool>(),
        ) {
            let metric = if cond { Metric::ConditionNumber } else { Metric::MeanRatio };
            let s = sigma(&pts);
            let scale = pts.iter().flat_map(|p| p.iter()).fold(0.0f64, |m, v| m.max(v.abs()));
            // Keep away from the kink of the barrier and from near-degenerate scales.
            prop_assume!(scale > 0.1);
            prop_assume!(if delta == 0.0 { s > 0.05 } else { s.abs() > 1e-3 || delta > 1e-2 });
            let f = tet_distortion(metric, &pts, delta).unwrap();
            prop_assume!(f.value < 1e3);
            let step = 1e-6;
            let (g, h) = numeric_grad(metric, &pts, delta, step);
            let gn = f.grad.iter().map(|v| v * v).sum::<f64>().sqrt().max(1.0);
            let hn = f.hess.iter().flatten().map(|v| v * v).sum::<f64>().sqrt().max(1.0);
            for i in 0..3 {
                prop_assert!((g[i] - f.grad[i]).abs() < 1e-5 * gn, "grad {i}: {g:?} vs {:?}", f.grad);
                for j in 0..3 {
                    prop_assert!((h[i][j] - f.hess[i][j]).abs() < 1e-4 * hn, "hess {i}{j}: {h:?} vs {:?}", f.hess);
                }
            }
            let v = tet_distortion_value(metric, &pts, delta).unwrap();
            prop_assert!((v - f.value).abs() <= 1e-12 * f.value);
        }
    }
}
