//! Stretch-minimising reweighting of the patch maps (Yoshizawa, Belyaev, Seidel, "A fast and
//! simple stretch-minimizing mesh parameterization", SMI 2004).
//!
//! The mean value map squeezes thin features (ears) into tiny regions of a square. Each
//! iteration measures Sander's L2 stretch of the map square -> surface around every vertex j,
//! sigma_j, divides every weight towards j by it (w_ij <- w_ij / sigma_j) and solves the patch
//! again: neighbours are pulled less towards a squeezed vertex, so its triangles grow. The
//! weights stay positive and the boundary stays the convex square, so Tutte/Floater's theorem
//! still makes each map one-to-one; every iterate is still proven so by the exact validation,
//! and a patch keeps its least stretched validated iterate (its first map if none is better).

use super::cube::{self, Face};
use super::mean_value::{self, Weights};
use super::patches::Decomposition;
use super::topology::HalfEdges;
use super::validate::{self, PatchCheck};
use crate::error::Result;
use crate::geometry::{dot, tri_area, Point3};
use rayon::prelude::*;

/// Sander's L2 stretch squared of the linear map from plane triangle p to surface triangle x
/// (the mean of the squared singular values), and the plane triangle's signed area.
pub fn l2_stretch_squared(x: [Point3; 3], p: [[f64; 2]; 3]) -> (f64, f64) {
    let [[s1, t1], [s2, t2], [s3, t3]] = p;
    let area = 0.5 * ((s2 - s1) * (t3 - t1) - (s3 - s1) * (t2 - t1));
    let ds: Point3 = [0, 1, 2].map(|k| (x[0][k] * (t2 - t3) + x[1][k] * (t3 - t1) + x[2][k] * (t1 - t2)) / (2.0 * area));
    let dt: Point3 = [0, 1, 2].map(|k| (x[0][k] * (s3 - s2) + x[1][k] * (s1 - s3) + x[2][k] * (s2 - s1)) / (2.0 * area));
    (0.5 * (dot(ds, ds) + dot(dt, dt)), area)
}

/// Patch `face`'s triangles, each with its L2 stretch squared, its square area (signed) and
/// its surface area.
fn stretch_terms<'a>(d: &'a Decomposition, uvw: &'a [Point3], face: Face) -> impl Iterator<Item = (&'a [u32; 3], f64, f64, f64)> + 'a {
    d.f.iter().zip(&d.label).filter(move |(_, &l)| l == face).map(move |(tri, _)| {
        let x = tri.map(|i| d.v[i as usize]);
        let (s2, pa) = l2_stretch_squared(x, tri.map(|i| cube::to_face(face, uvw[i as usize])));
        (tri, s2, pa, tri_area(&d.v, tri))
    })
}

/// The L2 stretch of patch `face`, sqrt(sum A sigma^2 / sum A) * sqrt(sum A' / sum A) with A the
/// surface and A' the square's areas: 1 for a map that is an isometry up to scale, larger the
/// more some part is squeezed. Infinite if a triangle is degenerate.
pub fn patch_stretch(d: &Decomposition, uvw: &[Point3], face: Face) -> f64 {
    let (mut num, mut area, mut param) = (0.0, 0.0, 0.0);
    for (_, s2, pa, a) in stretch_terms(d, uvw, face) {
        num += a * s2;
        area += a;
        param += pa;
    }
    let s = (num / area).sqrt() * (param / area).sqrt();
    if s.is_finite() {
        s
    } else {
        f64::INFINITY
    }
}

/// What the reweighting did, per patch.
#[derive(Debug, Clone, Default)]
pub struct StretchReport {
    /// The L2 stretch of each patch's first map and of the map kept.
    pub before: [f64; 6],
    pub after: [f64; 6],
    /// Iterations whose map each patch kept (0: the first map).
    pub kept: [usize; 6],
}

/// Up to `iterations` reweightings of each patch of the validated map `uvw` (solved with
/// `weights`). Returns the map kept (each patch its least stretched validated iterate), its
/// exact checks, and the report. A patch stops at its first iterate that is not one-to-one or
/// not less stretched.
pub fn reduce_stretch(d: &Decomposition, he: &HalfEdges, uvw: &[Point3], weights: &[Weights; 6], iterations: usize) -> Result<(Vec<Point3>, Vec<PatchCheck>, StretchReport)> {
    let boundary = mean_value::boundary_positions(d);
    let mut best = uvw.to_vec();
    let mut current = uvw.to_vec();
    let mut report = StretchReport::default();
    for face in 0..6u8 {
        report.before[face as usize] = patch_stretch(d, uvw, face);
    }
    report.after = report.before;
    let mut scale = vec![vec![1.0; d.v.len()]; 6];
    let mut active = [true; 6];
    for it in 1..=iterations {
        if !active.iter().any(|&a| a) {
            break;
        }
        let solved: Vec<Option<Result<Vec<(u32, [f64; 2])>>>> = scale
            .par_iter_mut()
            .enumerate()
            .map(|(face, sc)| {
                active[face].then(|| {
                    divide_by_vertex_stretch(d, &current, face as Face, sc);
                    mean_value::solve_patch_scaled(d, &boundary, face as Face, weights[face], Some(sc))
                })
            })
            .collect();
        let mut new_values = vec![Vec::new(); 6];
        for (face, r) in solved.into_iter().enumerate() {
            match r {
                Some(Ok(values)) => {
                    for &(vi, st) in &values {
                        current[vi as usize] = cube::from_face(face as Face, st);
                    }
                    new_values[face] = values;
                }
                // A solve that fails (weights out of range) ends this patch's iterations.
                Some(Err(_)) => active[face] = false,
                None => {}
            }
        }
        let checks = validate::validate(&d.f, &d.label, &current, he);
        for face in 0..6 {
            if !active[face] {
                continue;
            }
            let s = patch_stretch(d, &current, face as Face);
            if checks[face].is_bijective() && s < report.after[face] {
                for &(vi, _) in &new_values[face] {
                    best[vi as usize] = current[vi as usize];
                }
                report.after[face] = s;
                report.kept[face] = it;
            } else {
                active[face] = false;
            }
        }
    }
    let checks = validate::validate(&d.f, &d.label, &best, he);
    Ok((best, checks, report))
}

/// scale[j] /= sigma_j over patch `face`'s vertices, sigma_j = sqrt(sum A sigma^2 / sum A) over
/// the patch's triangles around j (A the surface area). Rescaled so the largest is 1 (a common
/// factor changes no convex combination) to keep repeated divisions in range.
fn divide_by_vertex_stretch(d: &Decomposition, uvw: &[Point3], face: Face, scale: &mut [f64]) {
    let mut num = vec![0.0; d.v.len()];
    let mut den = vec![0.0; d.v.len()];
    for (tri, s2, _, a) in stretch_terms(d, uvw, face) {
        for &i in tri {
            num[i as usize] += a * s2;
            den[i as usize] += a;
        }
    }
    let mut largest = 0.0f64;
    for j in 0..scale.len() {
        if den[j] > 0.0 {
            let sigma = (num[j] / den[j]).sqrt();
            if sigma.is_finite() && sigma > 0.0 {
                scale[j] /= sigma;
            }
            largest = largest.max(scale[j]);
        }
    }
    if largest > 0.0 && largest.is_finite() {
        for s in scale.iter_mut() {
            // The floor keeps every weight positive (and so the map one-to-one) however often divided.
            *s = (*s / largest).max(1e-150);
        }
    }
}
