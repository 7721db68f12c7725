//! Validity: the Jacobian J = dS/d(u, v, w) of each Bezier element at its centre (the paper's
//! check) and at its 4 x 4 x 4 Gauss-Legendre points; the scaled Jacobian
//! det J / (|S_u| |S_v| |S_w|) in [-1, 1].

use super::bezier::BezierCell;
use crate::geometry::{cross, dot, norm, Point3};
use rayon::prelude::*;

/// Gauss-Legendre nodes on [0, 1] (4 points).
pub const GAUSS4: [f64; 4] = [
    0.5 - 0.430568155797026287612,
    0.5 - 0.169990521792428132603,
    0.5 + 0.169990521792428132603,
    0.5 + 0.430568155797026287612,
];

/// det and scaled Jacobian of the columns S_u, S_v, S_w.
#[inline]
pub fn det_and_scaled(dx: &[Point3; 3]) -> (f64, f64) {
    let det = dot(dx[0], cross(dx[1], dx[2]));
    let n = norm(dx[0]) * norm(dx[1]) * norm(dx[2]);
    (det, if n > 0.0 { det / n } else { 0.0 })
}

/// Per element: the scaled Jacobian at the centre, the smallest scaled Jacobian and the
/// smallest determinant (along the element's local coordinates) over the Gauss points, and the
/// Gauss point (index a + 4 b + 16 c of GAUSS4[a], GAUSS4[b], GAUSS4[c]) with the smallest
/// scaled Jacobian.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellJacobian {
    pub sj_centre: f64,
    pub sj_min: f64,
    pub det_min: f64,
    pub worst_gauss: u8,
}

/// Local coordinates of Gauss point k (index as in [`CellJacobian::worst_gauss`]).
pub fn gauss_point(k: usize) -> [f64; 3] {
    [GAUSS4[k % 4], GAUSS4[(k / 4) % 4], GAUSS4[k / 16]]
}

pub fn cell_jacobian(c: &BezierCell) -> CellJacobian {
    let (_, d) = c.eval([0.5; 3]);
    let (_, sj_centre) = det_and_scaled(&d);
    let mut sj_min = f64::INFINITY;
    let mut det_min = f64::INFINITY;
    let mut worst_gauss = 0;
    for (k, d) in c.grid_derivatives(&GAUSS4).iter().enumerate() {
        let (det, sj) = det_and_scaled(d);
        if sj < sj_min {
            sj_min = sj;
            worst_gauss = k as u8;
        }
        det_min = det_min.min(det);
    }
    CellJacobian { sj_centre, sj_min, det_min, worst_gauss }
}

pub fn all_cell_jacobians(cells: &[BezierCell]) -> Vec<CellJacobian> {
    cells.par_iter().map(cell_jacobian).collect()
}
