//! Blending functions: B_a(u, v, w) = N[Ka_u](u) N[Ka_v](v) N[Ka_w](w), each factor the one
//! cubic B-spline on the anchor's 5 local knots (Cox-de Boor), and the rational T-spline
//! basis R_a = B_a / sum_b B_b (the paper's Section 5: an octree T-mesh is not a partition of
//! unity without the denominator).

use super::anchors::KnotVectors;
use super::tmesh::{TMesh, GRID};
use rayon::prelude::*;

/// a / b, with 0 for an empty knot span (repeated knots).
#[inline]
fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        0.0
    }
}

/// The cubic B-spline on 5 non-decreasing knots in [0, 1] at x, and its derivative
/// (Cox-de Boor). Spans are half-open [t_i, t_i+1), except that the cube's end x = 1 belongs to
/// the last non-empty span below it, so clamped functions take their limit values there.
#[inline]
pub fn bspline(t: &[f64; 5], x: f64) -> (f64, f64) {
    if !(x >= t[0] && (x < t[4] || (x == 1.0 && t[4] == 1.0 && t[0] < 1.0))) {
        return (0.0, 0.0);
    }
    let mut n0 = [0.0; 4];
    let mut found = false;
    for i in 0..4 {
        if x >= t[i] && x < t[i + 1] {
            n0[i] = 1.0;
            found = true;
        }
    }
    if !found {
        // x == 1 == t[4]: the last non-empty span.
        if let Some(i) = (0..4).rev().find(|&i| t[i] < t[i + 1]) {
            n0[i] = 1.0;
        }
    }
    let mut n1 = [0.0; 3];
    for i in 0..3 {
        n1[i] = ratio(x - t[i], t[i + 1] - t[i]) * n0[i] + ratio(t[i + 2] - x, t[i + 2] - t[i + 1]) * n0[i + 1];
    }
    let mut n2 = [0.0; 2];
    for i in 0..2 {
        n2[i] = ratio(x - t[i], t[i + 2] - t[i]) * n1[i] + ratio(t[i + 3] - x, t[i + 3] - t[i + 1]) * n1[i + 1];
    }
    let v = ratio(x - t[0], t[3] - t[0]) * n2[0] + ratio(t[4] - x, t[4] - t[1]) * n2[1];
    let dv = 3.0 * (ratio(n2[0], t[3] - t[0]) - ratio(n2[1], t[4] - t[1]));
    (v, dv)
}

/// B_a at x (unit-cube coordinates).
#[inline]
pub fn blend(kv: &KnotVectors, x: [f64; 3]) -> f64 {
    bspline(&kv[0], x[0]).0 * bspline(&kv[1], x[1]).0 * bspline(&kv[2], x[2]).0
}

/// The support box [lo, hi] of B_a in grid units (may reach outside the cube).
pub fn support(kv: &KnotVectors) -> ([i64; 3], [i64; 3]) {
    let g = GRID as f64;
    ([0, 1, 2].map(|d| (kv[d][0] * g).round() as i64), [0, 1, 2].map(|d| (kv[d][4] * g).round() as i64))
}

/// For each leaf (indexed like `leaves`), the anchors whose support meets its interior,
/// sorted. `leaf_index[c]` maps a cell index to its position in `leaves`.
pub fn leaf_functions(tm: &TMesh, leaves: &[usize], knots: &[KnotVectors]) -> Vec<Vec<u32>> {
    let mut leaf_index = vec![u32::MAX; tm.cells.len()];
    for (i, &c) in leaves.iter().enumerate() {
        leaf_index[c] = i as u32;
    }
    let mut pairs: Vec<(u32, u32)> = knots
        .par_iter()
        .enumerate()
        .flat_map_iter(|(a, kv)| {
            let (lo, hi) = support(kv);
            let li = &leaf_index;
            tm.leaves_overlapping(lo, hi).into_iter().map(move |c| (li[c], a as u32))
        })
        .collect();
    pairs.par_sort_unstable();
    let mut out = vec![Vec::new(); leaves.len()];
    for (l, a) in pairs {
        out[l as usize].push(a);
    }
    out
}

/// The rational basis at x: (anchor, R_a(x)) for the functions in `candidates` that do not
/// vanish there (candidates must hold every function whose support holds x).
pub fn rational_basis(knots: &[KnotVectors], candidates: &[u32], x: [f64; 3]) -> Vec<(u32, f64)> {
    // Candidates share few knot vectors per axis: each distinct one is evaluated once.
    let mut seen: [Vec<([f64; 5], f64)>; 3] = Default::default();
    let mut factor = |d: usize, t: &[f64; 5]| -> f64 {
        if let Some(&(_, v)) = seen[d].iter().find(|(k, _)| k == t) {
            return v;
        }
        let v = bspline(t, x[d]).0;
        seen[d].push((*t, v));
        v
    };
    let mut out: Vec<(u32, f64)> = candidates
        .iter()
        .filter_map(|&a| {
            let kv = &knots[a as usize];
            let b = factor(0, &kv[0]) * factor(1, &kv[1]) * factor(2, &kv[2]);
            (b != 0.0).then_some((a, b))
        })
        .collect();
    let sum: f64 = out.iter().map(|&(_, b)| b).sum();
    for r in &mut out {
        r.1 /= sum;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_cubic_bspline_values_and_derivative() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let (v, d) = bspline(&t, 1.0);
        assert!((v - 1.0 / 6.0).abs() < 1e-15 && (d - 0.5).abs() < 1e-15);
        let (v, d) = bspline(&t, 2.0);
        assert!((v - 2.0 / 3.0).abs() < 1e-15 && d.abs() < 1e-15);
        assert_eq!(bspline(&t, 4.0), (0.0, 0.0));
        assert_eq!(bspline(&t, -0.1), (0.0, 0.0));
        // Clamped ends: the open basis on 0,0,0,0,1,1,1,1 is the Bernstein basis.
        let c = [[0.0, 0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 1.0, 1.0, 1.0], [0.0, 1.0, 1.0, 1.0, 1.0]];
        for &x in &[0.0f64, 0.3, 0.8, 1.0] {
            let b = [(1.0 - x).powi(3), 3.0 * x * (1.0 - x).powi(2), 3.0 * x * x * (1.0 - x), x.powi(3)];
            for k in 0..4 {
                assert!((bspline(&c[k], x).0 - b[k]).abs() < 1e-15, "{k} {x}");
            }
        }
        // The derivative against a central difference on a non-uniform vector.
        let t = [0.0, 0.3, 0.5, 1.1, 1.2];
        for &x in &[0.1, 0.4, 0.7, 1.15] {
            let h = 1e-6;
            let fd = (bspline(&t, x + h).0 - bspline(&t, x - h).0) / (2.0 * h);
            assert!((fd - bspline(&t, x).1).abs() < 1e-6, "{x}");
        }
    }
}
