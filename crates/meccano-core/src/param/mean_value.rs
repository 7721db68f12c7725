//! Floater's mean value parameterization of each patch onto its square face.
//!
//! The twelve curves are parameterized once each by normalized chord length along their cube
//! edge (so both patches of a curve see the same numbers and the map is continuous across
//! cube edges), corners go to cube corners, and each interior vertex becomes the convex
//! combination of its neighbours with Floater's mean value weights (Floater 2003): with a
//! convex boundary and no dividing edge this is one-to-one (Tutte, Floater). The linear
//! system is solved per patch with faer's sparse LU plus one step of iterative refinement.

use super::cube::{self, Face};
use super::patches::Decomposition;
use crate::error::{MeccanoError, Result};
use crate::geometry::{norm, sub, Point3};
use super::sparse_lu::sparse_lu_solve;
use crate::geometry::tan_half_angle;
use faer::sparse::Triplet;
use faer::Mat;
use rayon::prelude::*;

/// Convex-combination weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weights {
    /// Floater's mean value weights: low angle distortion, reproduces planar patches.
    MeanValue,
    /// Tutte's uniform weights: the most robust fallback.
    Uniform,
}

/// Unit-cube position of each boundary vertex (corners and curve vertices), NaN elsewhere.
/// d: the decomposition. Returns uvw #V' by 3.
pub fn boundary_positions(d: &Decomposition) -> Vec<Point3> {
    let mut uvw = vec![[f64::NAN; 3]; d.v.len()];
    for (c, &vi) in d.corners.iter().enumerate() {
        uvw[vi as usize] = cube::corner_point(c);
    }
    for curve in &d.curves {
        let (a, b) = curve.faces;
        let mut base = [0.0; 3];
        base[cube::axis(a)] = cube::side(a) as f64;
        base[cube::axis(b)] = cube::side(b) as f64;
        let steps: Vec<f64> = curve.vertices.windows(2).map(|w| norm(sub(d.v[w[1] as usize], d.v[w[0] as usize]))).collect();
        let total: f64 = steps.iter().sum();
        let mut s = 0.0;
        let last = curve.vertices.len() - 1;
        for (i, &vi) in curve.vertices.iter().enumerate().take(last).skip(1) {
            s += steps[i - 1];
            let mut p = base;
            p[curve.free_axis] = s / total;
            uvw[vi as usize] = p;
        }
    }
    uvw
}

/// Maps every vertex of the decomposition into the unit cube's boundary.
/// Inputs: d (the decomposition), weights (per patch; 6 entries).
/// Output: uvw #V' by 3, each vertex on the face of its patch (boundary vertices on cube edges).
pub fn parameterize_patches(d: &Decomposition, weights: &[Weights; 6]) -> Result<Vec<Point3>> {
    let mut uvw = boundary_positions(d);
    let solved: Vec<Result<Vec<(u32, [f64; 2])>>> = (0..6u8)
        .into_par_iter()
        .map(|face| solve_patch(d, &uvw, face, weights[face as usize]))
        .collect();
    for (face, r) in solved.into_iter().enumerate() {
        for (vi, st) in r? {
            uvw[vi as usize] = cube::from_face(face as Face, st);
        }
    }
    Ok(uvw)
}

/// Solves patch `face` for its interior vertices: returns (vertex, frame coordinates) pairs.
/// uvw: boundary positions (#V' by 3; NaN for interior vertices).
pub fn solve_patch(d: &Decomposition, uvw: &[Point3], face: Face, weights: Weights) -> Result<Vec<(u32, [f64; 2])>> {
    solve_patch_scaled(d, uvw, face, weights, None)
}

/// [`solve_patch`] with each weight w_ij multiplied by `scale[j]` (#V', positive and finite),
/// which keeps the weights positive and so the map one-to-one ([`super::stretch`] uses it).
pub fn solve_patch_scaled(d: &Decomposition, uvw: &[Point3], face: Face, weights: Weights, scale: Option<&[f64]>) -> Result<Vec<(u32, [f64; 2])>> {
    let tris: Vec<usize> = (0..d.f.len()).filter(|&t| d.label[t] == face).collect();
    // Interior vertices: not on any corner or curve.
    let mut local = vec![u32::MAX; d.v.len()];
    let mut interior = Vec::new();
    for &t in &tris {
        for &i in &d.f[t] {
            if uvw[i as usize][0].is_nan() && local[i as usize] == u32::MAX {
                local[i as usize] = interior.len() as u32;
                interior.push(i);
            }
        }
    }
    let n = interior.len();
    if n == 0 {
        return Ok(Vec::new());
    }
    let mut row_sum = vec![0.0; n];
    let mut entries: Vec<(usize, u32, f64)> = Vec::with_capacity(6 * tris.len());
    for &t in &tris {
        let tri = d.f[t];
        for k in 0..3 {
            let i = tri[k];
            let li = local[i as usize];
            if li == u32::MAX {
                continue;
            }
            let (j, m) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
            let (a, b) = (sub(d.v[j as usize], d.v[i as usize]), sub(d.v[m as usize], d.v[i as usize]));
            let (wj, wm) = match weights {
                Weights::MeanValue => {
                    let th = tan_half_angle(a, b);
                    (th / norm(a), th / norm(b))
                }
                Weights::Uniform => (0.5, 0.5),
            };
            let (wj, wm) = scale.map_or((wj, wm), |sc| (wj * sc[j as usize], wm * sc[m as usize]));
            if !(wj.is_finite() && wm.is_finite() && wj > 0.0 && wm > 0.0) {
                return Err(MeccanoError::InvalidInput(format!(
                    "mean value weights undefined at vertex {i} (triangle {} has a zero-length edge or angle)", d.parent[t])));
            }
            row_sum[li as usize] += wj + wm;
            entries.push((li as usize, j, wj));
            entries.push((li as usize, m, wm));
        }
    }
    let mut triplets: Vec<Triplet<usize, usize, f64>> = (0..n).map(|i| Triplet::new(i, i, 1.0)).collect();
    let mut rhs = Mat::<f64>::zeros(n, 2);
    for &(i, j, w) in &entries {
        let lam = w / row_sum[i];
        let lj = local[j as usize];
        if lj == u32::MAX {
            let st = cube::to_face(face, uvw[j as usize]);
            rhs[(i, 0)] += lam * st[0];
            rhs[(i, 1)] += lam * st[1];
        } else {
            triplets.push(Triplet::new(i, lj as usize, -lam));
        }
    }
    let x = sparse_lu_solve(n, &triplets, rhs).map_err(|e| MeccanoError::InvalidInput(format!("patch {face}: {e}")))?;
    Ok(interior.iter().enumerate().map(|(i, &vi)| (vi, [x[(i, 0)], x[(i, 1)]])).collect())
}
