//! Bezier extraction (Scott et al., IJNME 2011): every T-mesh leaf, cut by the knot planes of
//! the blending functions that cross its interior (none on most leaves), becomes cubic Bezier
//! elements. On an element each blending function is one tricubic polynomial, written in the
//! 64 Bernstein polynomials b_i(s) b_j(t) b_k(r) (index i + 4 j + 16 k, i along x) by its row
//! of the extraction operator, the tensor product of three 1-D rows. The rational T-spline
//! S = sum P_a B_a / sum B_b is then the rational Bezier element with weights
//! w_k = sum_a C_ak and points Q_k = (sum_a P_a C_ak) / w_k.

use super::anchors::KnotVectors;
use super::basis::bspline;
use super::tmesh::TMesh;
use crate::geometry::Point3;
use rayon::prelude::*;

/// One Bezier element: its box in unit-cube coordinates, the leaf it lies in, the blending
/// functions that do not vanish on it and their extraction rows in tensor form: function r's
/// row of the extraction operator is C[r][i + 4 j + 16 k] = rows[r][0][i] rows[r][1][j] rows[r][2][k].
#[derive(Clone, Debug)]
pub struct Element {
    pub leaf: u32,
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    pub funcs: Vec<u32>,
    pub rows: Vec<[[f64; 4]; 3]>,
}

impl Element {
    /// Row r of the extraction operator (64 Bernstein coefficients).
    pub fn operator_row(&self, r: usize) -> [f64; 64] {
        let [cu, cv, cw] = self.rows[r];
        std::array::from_fn(|n| cu[n % 4] * cv[(n / 4) % 4] * cw[n / 16])
    }
}

/// Cubic Bernstein values at t.
#[inline]
pub fn bernstein(t: f64) -> [f64; 4] {
    let s = 1.0 - t;
    [s * s * s, 3.0 * t * s * s, 3.0 * t * t * s, t * t * t]
}

/// Cubic Bernstein derivatives at t.
#[inline]
pub fn bernstein_d(t: f64) -> [f64; 4] {
    let s = 1.0 - t;
    [-3.0 * s * s, 3.0 * s * s - 6.0 * t * s, 6.0 * t * s - 3.0 * t * t, 3.0 * t * t]
}

const SAMPLES: [f64; 4] = [0.125, 0.375, 0.625, 0.875];

/// The inverse of the 4 x 4 matrix M_jk = b_k(SAMPLES[j]) (Gauss-Jordan with pivoting).
fn sample_inverse() -> [[f64; 4]; 4] {
    let mut a = [[0.0; 8]; 4];
    for j in 0..4 {
        let b = bernstein(SAMPLES[j]);
        for k in 0..4 {
            a[j][k] = b[k];
        }
        a[j][4 + j] = 1.0;
    }
    for c in 0..4 {
        let p = (c..4).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs())).unwrap();
        a.swap(c, p);
        let d = a[c][c];
        for k in 0..8 {
            a[c][k] /= d;
        }
        for r in 0..4 {
            if r != c {
                let f = a[r][c];
                for k in 0..8 {
                    a[r][k] -= f * a[c][k];
                }
            }
        }
    }
    let mut inv = [[0.0; 4]; 4];
    for j in 0..4 {
        for k in 0..4 {
            inv[j][k] = a[j][4 + k];
        }
    }
    inv
}

/// Bernstein coefficients on [a, b] of the cubic B-spline t, which must be one polynomial there.
pub fn extract_1d(t: &[f64; 5], a: f64, b: f64, inv: &[[f64; 4]; 4]) -> [f64; 4] {
    let v = SAMPLES.map(|s| bspline(t, a + s * (b - a)).0);
    let mut c = [0.0; 4];
    for k in 0..4 {
        for j in 0..4 {
            c[k] += inv[k][j] * v[j];
        }
    }
    c
}

/// The Bezier elements of every leaf (indexed like `leaves`), with their extraction operators.
pub fn extract(tm: &TMesh, leaves: &[usize], knots: &[KnotVectors], leaf_funcs: &[Vec<u32>]) -> Vec<Element> {
    let inv = sample_inverse();
    leaves
        .par_iter()
        .enumerate()
        .flat_map_iter(|(l, &c)| {
            let (lo, hi) = tm.cells[c].unit_box();
            let funcs = &leaf_funcs[l];
            // Break points per axis: the leaf's faces and every knot strictly inside it.
            let cuts: Vec<Vec<f64>> = (0..3)
                .map(|d| {
                    let mut v = vec![lo[d], hi[d]];
                    for &a in funcs {
                        v.extend(knots[a as usize][d].iter().copied().filter(|&k| k > lo[d] && k < hi[d]));
                    }
                    v.sort_by(f64::total_cmp);
                    v.dedup();
                    v
                })
                .collect();
            // The 1-D rows of each function on each interval of each axis, computed once per leaf
            // in one flat table (None where the function's support misses the interval).
            let n = [cuts[0].len() - 1, cuts[1].len() - 1, cuts[2].len() - 1];
            let off = [0, n[0], n[0] + n[1]];
            let stride = n[0] + n[1] + n[2];
            let mut rows1d: Vec<Option<[f64; 4]>> = Vec::with_capacity(funcs.len() * stride);
            // Few distinct knot vectors per axis on a leaf (4 on a uniform region): each one's
            // rows are computed once.
            let mut seen: [Vec<([f64; 5], usize)>; 3] = Default::default();
            for &a in funcs {
                let kv = &knots[a as usize];
                for d in 0..3 {
                    let at = rows1d.len();
                    if let Some(&(_, from)) = seen[d].iter().find(|(k, _)| *k == kv[d]) {
                        rows1d.extend_from_within(from..from + n[d]);
                    } else {
                        seen[d].push((kv[d], at));
                        rows1d.extend(cuts[d].windows(2).map(|w| (kv[d][0] < w[1] && kv[d][4] > w[0]).then(|| extract_1d(&kv[d], w[0], w[1], &inv))));
                    }
                }
            }
            let mut out = Vec::with_capacity(n[0] * n[1] * n[2]);
            for k in 0..n[2] {
                for j in 0..n[1] {
                    for i in 0..n[0] {
                        let elo = [cuts[0][i], cuts[1][j], cuts[2][k]];
                        let ehi = [cuts[0][i + 1], cuts[1][j + 1], cuts[2][k + 1]];
                        let mut fr: Vec<(u32, [[f64; 4]; 3])> = Vec::with_capacity(funcs.len());
                        for (f, &a) in funcs.iter().enumerate() {
                            let r = &rows1d[f * stride..(f + 1) * stride];
                            if let (Some(cu), Some(cv), Some(cw)) = (r[off[0] + i], r[off[1] + j], r[off[2] + k]) {
                                fr.push((a, [cu, cv, cw]));
                            }
                        }
                        // Equal w- and v-rows adjacent, for the factorised sum (`extraction_sum`).
                        let bits = |c: &[f64; 4]| c.map(f64::to_bits);
                        fr.sort_by(|x, y| (bits(&x.1[2]), bits(&x.1[1]), x.0).cmp(&(bits(&y.1[2]), bits(&y.1[1]), y.0)));
                        let (ef, rows) = fr.into_iter().unzip();
                        out.push(Element { leaf: l as u32, lo: elo, hi: ehi, funcs: ef, rows });
                    }
                }
            }
            out
        })
        .collect()
}

/// A rational Bezier element: 64 points and weights.
#[derive(Clone, Debug)]
pub struct BezierCell {
    pub points: [Point3; 64],
    pub weights: [f64; 64],
}

/// The sum over an element's functions of their extraction rows times one 4-vector each,
/// sum_r C_rk v_r for k < 64 (`value` None: the function is left out). The functions are
/// sorted by their w- and v-rows at extraction, so the sum is factorised: per run of equal
/// (v, w) rows one u-contraction, per run of equal w rows one v-contraction (on a uniform
/// region 4 distinct rows per axis: a quarter of the products of the plain sum).
pub fn extraction_sum(e: &Element, value: impl Fn(u32) -> Option<[f64; 4]>) -> [[f64; 4]; 64] {
    let mut hp = [[0.0f64; 4]; 64];
    let n = e.funcs.len();
    let mut r = 0;
    while r < n {
        let cw = e.rows[r][2];
        let mut g = [[0.0f64; 4]; 16];
        let mut any_w = false;
        while r < n && e.rows[r][2] == cw {
            let cv = e.rows[r][1];
            let mut h = [[0.0f64; 4]; 4];
            let mut any_v = false;
            while r < n && e.rows[r][2] == cw && e.rows[r][1] == cv {
                if let Some(p) = value(e.funcs[r]) {
                    let cu = e.rows[r][0];
                    for i in 0..4 {
                        for q in 0..4 {
                            h[i][q] += cu[i] * p[q];
                        }
                    }
                    any_v = true;
                }
                r += 1;
            }
            if any_v {
                for j in 0..4 {
                    for i in 0..4 {
                        for q in 0..4 {
                            g[i + 4 * j][q] += cv[j] * h[i][q];
                        }
                    }
                }
                any_w = true;
            }
        }
        if any_w {
            for k in 0..4 {
                for ij in 0..16 {
                    for q in 0..4 {
                        hp[ij + 16 * k][q] += cw[k] * g[ij][q];
                    }
                }
            }
        }
    }
    hp
}

/// The Bezier points and weights of an element for control points `control` (one per anchor).
pub fn bezier_cell(e: &Element, control: &[Point3]) -> BezierCell {
    // Homogeneous (w P, w) in one 4-vector per Bezier point.
    let hp = extraction_sum(e, |a| {
        let p = control[a as usize];
        Some([p[0], p[1], p[2], 1.0])
    });
    let points = std::array::from_fn(|k| [hp[k][0] / hp[k][3], hp[k][1] / hp[k][3], hp[k][2] / hp[k][3]]);
    BezierCell { points, weights: std::array::from_fn(|k| hp[k][3]) }
}

impl BezierCell {
    /// The map and its derivatives along the element's local coordinates s in [0,1]^3.
    pub fn eval(&self, s: [f64; 3]) -> (Point3, [Point3; 3]) {
        let b = s.map(bernstein);
        let db = s.map(bernstein_d);
        let mut n = [0.0; 3];
        let mut dn = [[0.0; 3]; 3];
        let mut w = 0.0;
        let mut dw = [0.0; 3];
        for k in 0..4 {
            for j in 0..4 {
                for i in 0..4 {
                    let idx = i + 4 * j + 16 * k;
                    let wk = self.weights[idx];
                    let q = self.points[idx];
                    let f = b[0][i] * b[1][j] * b[2][k];
                    let g = [db[0][i] * b[1][j] * b[2][k], b[0][i] * db[1][j] * b[2][k], b[0][i] * b[1][j] * db[2][k]];
                    w += wk * f;
                    for d in 0..3 {
                        n[d] += wk * f * q[d];
                        dw[d] += wk * g[d];
                        for e in 0..3 {
                            dn[d][e] += wk * g[d] * q[e];
                        }
                    }
                }
            }
        }
        let x = [n[0] / w, n[1] / w, n[2] / w];
        let dx = std::array::from_fn(|d| std::array::from_fn(|e| (dn[d][e] - x[e] * dw[d]) / w));
        (x, dx)
    }
}

impl BezierCell {
    /// Derivatives along the local coordinates at the tensor grid of points t[a] x t[b] x t[c]
    /// (sum factorisation of the homogeneous form), in order a + 4 b + 16 c.
    pub fn grid_derivatives(&self, t: &[f64; 4]) -> [[Point3; 3]; 64] {
        let b = t.map(bernstein);
        let db = t.map(bernstein_d);
        // Homogeneous coefficients h[n] = (w Q, w).
        let h: [[f64; 4]; 64] = std::array::from_fn(|n| {
            let w = self.weights[n];
            [w * self.points[n][0], w * self.points[n][1], w * self.points[n][2], w]
        });
        // Contract i: t1[v][a][j + 4 k][c], v = 0 value, 1 derivative.
        let mut t1 = [[[[0.0; 4]; 16]; 4]; 2];
        for jk in 0..16 {
            for a in 0..4 {
                for i in 0..4 {
                    let hv = h[i + 4 * jk];
                    for c in 0..4 {
                        t1[0][a][jk][c] += b[a][i] * hv[c];
                        t1[1][a][jk][c] += db[a][i] * hv[c];
                    }
                }
            }
        }
        // Contract j: t2[m][a + 4 bb][k][c], m: 0 = (v, v), 1 = (d, v), 2 = (v, d).
        let mut t2 = [[[[0.0; 4]; 4]; 16]; 3];
        for a in 0..4 {
            for bb in 0..4 {
                for k in 0..4 {
                    for j in 0..4 {
                        for c in 0..4 {
                            t2[0][a + 4 * bb][k][c] += b[bb][j] * t1[0][a][j + 4 * k][c];
                            t2[1][a + 4 * bb][k][c] += b[bb][j] * t1[1][a][j + 4 * k][c];
                            t2[2][a + 4 * bb][k][c] += db[bb][j] * t1[0][a][j + 4 * k][c];
                        }
                    }
                }
            }
        }
        let mut out = [[[0.0; 3]; 3]; 64];
        for cc in 0..4 {
            for ab in 0..16 {
                // value, d/ds, d/dt, d/dr of the homogeneous form.
                let mut f = [[0.0; 4]; 4];
                for k in 0..4 {
                    for c in 0..4 {
                        f[0][c] += b[cc][k] * t2[0][ab][k][c];
                        f[1][c] += b[cc][k] * t2[1][ab][k][c];
                        f[2][c] += b[cc][k] * t2[2][ab][k][c];
                        f[3][c] += db[cc][k] * t2[0][ab][k][c];
                    }
                }
                let w = f[0][3];
                let x = [f[0][0] / w, f[0][1] / w, f[0][2] / w];
                out[ab + 16 * cc] = std::array::from_fn(|d| std::array::from_fn(|e| (f[d + 1][e] - x[e] * f[d + 1][3]) / w));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_derivatives_agree_with_pointwise_evaluation() {
        let mut c = BezierCell { points: [[0.0; 3]; 64], weights: [1.0; 64] };
        for n in 0..64 {
            let (i, j, k) = ((n % 4) as f64, ((n / 4) % 4) as f64, (n / 16) as f64);
            c.points[n] = [i + 0.1 * (j * k).sin(), j + 0.2 * (i + k).cos(), k * (1.0 + 0.05 * i * j)];
            c.weights[n] = 1.0 + 0.1 * ((n * 7) % 5) as f64;
        }
        let t = [0.1, 0.4, 0.55, 0.9];
        let g = c.grid_derivatives(&t);
        for n in 0..64 {
            let (_, d) = c.eval([t[n % 4], t[(n / 4) % 4], t[n / 16]]);
            for a in 0..3 {
                for e in 0..3 {
                    assert!((d[a][e] - g[n][a][e]).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn one_dimensional_extraction_reproduces_the_bspline() {
        let inv = sample_inverse();
        let t = [0.0, 0.25, 0.5, 1.0, 1.5];
        for (a, b) in [(0.0, 0.25), (0.25, 0.5), (0.5, 0.75), (0.75, 1.0), (1.0, 1.5)] {
            let c = extract_1d(&t, a, b, &inv);
            for s in [0.0, 0.1, 0.5, 0.93] {
                let bb = bernstein(s);
                let v: f64 = (0..4).map(|k| c[k] * bb[k]).sum();
                assert!((v - bspline(&t, a + s * (b - a)).0).abs() < 1e-14);
            }
        }
    }
}
