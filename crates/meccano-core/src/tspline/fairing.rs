//! Fairing of the control net: a discrete thin-plate energy of the control points along the
//! T-spline's knot lines, the regulariser of the faired fit.
//!
//! Along axis d the blending functions whose knot vectors agree on the other two axes and whose
//! d-vectors are consecutive windows of one knot sequence ([t0..t4] then [t1..t5]) are
//! neighbours on a knot line, as indices are in a tensor-product spline. For every interior
//! function a of a knot line, with its neighbours a- and a+ and Greville abscissae g-, g, g+,
//! the row is the second divided difference
//!   D2 = 2 / (h- + h+) ((P+ - P) / h+ - (P - P-) / h-),   h- = g - g-, h+ = g+ - g,
//! weighted by sqrt(V_a), V_a the product of the quarter supports of B_a: the sum of the squared
//! rows approximates int |S_uu|^2 + |S_vv|^2 + |S_ww|^2 over the unit cube. Its null space holds
//! the affine maps, so the energy does not shrink the solid, only bends the map towards being
//! locally affine; in the unit parametric cube and divided by the solid's squared diagonal it is
//! dimensionless, as the mean squared node error is (see `repair.rs`).

use super::anchors::KnotVectors;
use super::fit::Rows;
use std::collections::HashMap;

/// For each function and axis, its successor on the knot line along +axis (u32::MAX: none).
pub fn successors(knots: &[KnotVectors]) -> Vec<[u32; 3]> {
    // Knots are exact multiples of 2^-24, so bit patterns compare exactly.
    let key = |kv: &KnotVectors, d: usize, shift: usize| -> (u8, [u64; 14]) {
        let mut k = [0u64; 14];
        let mut n = 0;
        for (e, v) in kv.iter().enumerate() {
            if e != d {
                for &x in v {
                    k[n] = x.to_bits();
                    n += 1;
                }
            }
        }
        for i in 0..4 {
            k[n] = kv[d][i + shift].to_bits();
            n += 1;
        }
        (d as u8, k)
    };
    let mut first: HashMap<(u8, [u64; 14]), u32> = HashMap::with_capacity(3 * knots.len());
    for (b, kv) in knots.iter().enumerate() {
        for d in 0..3 {
            first.insert(key(kv, d, 0), b as u32);
        }
    }
    knots.iter().map(|kv| [0, 1, 2].map(|d| first.get(&key(kv, d, 1)).copied().unwrap_or(u32::MAX))).collect()
}

/// The fairing rows (right-hand side zero): one per interior function of a knot line and axis,
/// each scaled by `scale` (the square root of the energy's weight).
pub fn thin_plate_rows(knots: &[KnotVectors], scale: f64) -> Rows {
    let succ = successors(knots);
    let mut pred = vec![[u32::MAX; 3]; knots.len()];
    for (a, s) in succ.iter().enumerate() {
        for d in 0..3 {
            if s[d] != u32::MAX {
                pred[s[d] as usize][d] = a as u32;
            }
        }
    }
    let greville = |a: usize, d: usize| (knots[a][d][1] + knots[a][d][2] + knots[a][d][3]) / 3.0;
    let mut rows = Vec::new();
    for a in 0..knots.len() {
        let kv = &knots[a];
        let vol: f64 = (0..3).map(|d| (kv[d][4] - kv[d][0]) / 4.0).product();
        let w = scale * vol.sqrt();
        for d in 0..3 {
            let (p, n) = (pred[a][d], succ[a][d]);
            if p == u32::MAX || n == u32::MAX {
                continue;
            }
            let g = greville(a, d);
            let (hm, hp) = (g - greville(p as usize, d), greville(n as usize, d) - g);
            if !(hm > 0.0 && hp > 0.0) {
                continue;
            }
            let (cm, cp) = (2.0 / ((hm + hp) * hm), 2.0 / ((hm + hp) * hp));
            rows.push(vec![(p, w * cm), (a as u32, -w * (cm + cp)), (n, w * cp)]);
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::super::anchors::anchors;
    use super::super::tmesh::{TMesh, GRID};
    use super::*;

    fn energy(rows: &Rows, p: &[[f64; 3]]) -> f64 {
        rows.iter().map(|r| (0..3).map(|d| r.iter().map(|&(a, v)| v * p[a as usize][d]).sum::<f64>().powi(2)).sum::<f64>()).sum()
    }

    #[test]
    fn uniform_octree_knot_lines_are_the_tensor_index_lines() {
        let tm = TMesh::uniform(2);
        let (_, k) = anchors(&tm);
        let succ = successors(&k);
        // 7 functions per axis: 6 successors on each of the 49 lines of each axis.
        for d in 0..3 {
            assert_eq!(succ.iter().filter(|s| s[d] != u32::MAX).count(), 6 * 49);
        }
    }

    #[test]
    fn thin_plate_energy_vanishes_on_affine_control_nets_and_not_on_bent_ones() {
        // Adaptive: one cell of a 4^3 octree split (T-junctions).
        let mut tm = TMesh::uniform(2);
        let q = GRID / 8;
        let c = tm.leaf_at([3 * q, 3 * q, 3 * q]);
        tm.split(c);
        tm.balance();
        let (_, k) = anchors(&tm);
        let rows = thin_plate_rows(&k, 1.0);
        // Most knot lines of the uniform 4^3 net (735 rows) survive one split cell's T-junctions.
        assert!(rows.len() > 3 * 5 * 49 / 2, "{} rows", rows.len());
        let g: Vec<[f64; 3]> = k.iter().map(|kv| [0, 1, 2].map(|d| (kv[d][1] + kv[d][2] + kv[d][3]) / 3.0)).collect();
        // Control points of an affine map at the Greville points: the spline is that map, no energy.
        let affine: Vec<[f64; 3]> = g.iter().map(|x| [2.0 * x[0] + x[1] - 3.0, 0.5 * x[1] + 7.0, x[2] - x[0]]).collect();
        assert!(energy(&rows, &affine) < 1e-20);
        // A bent map: u^2 along x has int (2)^2 = 4 over the unit cube.
        let bent: Vec<[f64; 3]> = g.iter().map(|x| [x[0] * x[0], 0.0, 0.0]).collect();
        let e = energy(&rows, &bent);
        assert!(e > 1.0 && e < 8.0, "{e}");
    }
}
