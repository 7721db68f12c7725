//! The fit: control points P_a such that S(g_b) = sum_a P_a R_a(g_b) = phi(g_b) at every
//! interpolation point g_b (the paper's interpolation), a square sparse system with 3
//! right-hand sides, assembled in parallel. The collocation matrix of cubic B-splines at their
//! Greville points is well conditioned (on a uniform grid it is the Kronecker product of three
//! tridiagonal matrices with eigenvalues in [1/3, 1]), so faer's BiCGSTAB solves it in a few
//! dozen products; faer's sparse LU (with one step of iterative refinement) takes over if it
//! does not converge.
//!
//! The least-squares fit ([`least_squares`]) stacks more rows than unknowns (the interpolation
//! rows and one row per mesh node) and minimises the sum of squared residuals with faer's LSMR,
//! started from the interpolant: its residual is then never larger than the interpolant's.

use crate::error::{MeccanoError, Result};
use crate::geometry::Point3;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu};
use faer::sparse::{SparseColMat, Triplet};
use faer::matrix_free::bicgstab::{bicgstab, bicgstab_scratch, BicgParams};
use faer::matrix_free::lsmr::{lsmr, lsmr_scratch, LsmrParams};
use faer::matrix_free::{IdentityPrecond, InitialGuessStatus};
use faer::{Conj, Mat, Par};

/// A sparse matrix by rows: (column, value) pairs.
pub type Rows = Vec<Vec<(u32, f64)>>;

/// Node errors S(u_n) - x_n from the nodes' collocation rows (#nodes by 3).
pub fn node_residuals(rows: &Rows, control: &[Point3], at: &[Point3]) -> Vec<Point3> {
    use rayon::prelude::*;
    rows.par_iter()
        .zip(at.par_iter())
        .map(|(r, x)| {
            let mut y = [0.0; 3];
            for &(a, v) in r {
                for d in 0..3 {
                    y[d] += v * control[a as usize][d];
                }
            }
            crate::geometry::sub(y, *x)
        })
        .collect()
}

/// Largest and RMS length of residuals.
pub fn max_and_rms(res: &[Point3]) -> (f64, f64) {
    let sq: Vec<f64> = res.iter().map(|r| crate::geometry::dot(*r, *r)).collect();
    let max = sq.iter().fold(0.0f64, |m, &v| m.max(v)).sqrt();
    let rms = (sq.iter().sum::<f64>() / sq.len().max(1) as f64).sqrt();
    (max, rms)
}

/// Solves A X = B (A square, by rows; B n by 3). Returns X and the largest residual
/// |A X - B|_inf relative to |B|_inf.
pub fn solve(rows: &Rows, rhs: &[Point3]) -> Result<(Vec<Point3>, f64)> {
    solve_from(rows, rhs, rhs)
}

/// [`solve`] with BiCGSTAB started from `x0`.
pub fn solve_from(rows: &Rows, rhs: &[Point3], x0: &[Point3]) -> Result<(Vec<Point3>, f64)> {
    let n = rows.len();
    let triplets: Vec<Triplet<usize, usize, f64>> =
        rows.iter().enumerate().flat_map(|(r, row)| row.iter().map(move |&(c, v)| Triplet::new(r, c as usize, v))).collect();
    let fail = |what: String| MeccanoError::InvalidInput(format!("the T-spline interpolation system ({n} anchors): {what}"));
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets).map_err(|e| fail(format!("cannot assemble ({e:?})")))?;
    let b = Mat::<f64>::from_fn(n, 3, |i, d| rhs[i][d]);
    let scale = rhs.iter().flat_map(|p| p.iter()).fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
    let residual = |x: &Mat<f64>| {
        let mut r = b.clone();
        for t in &triplets {
            for c in 0..3 {
                r[(t.row, c)] -= t.val * x[(t.col, c)];
            }
        }
        r
    };
    let worst_of = |r: &Mat<f64>| (0..n).flat_map(|i| (0..3).map(move |c| (i, c))).fold(0.0f64, |m, (i, c)| m.max(r[(i, c)].abs()));
    let collect = |x: &Mat<f64>| -> Vec<Point3> { (0..n).map(|i| [x[(i, 0)], x[(i, 1)], x[(i, 2)]]).collect() };
    {
        let par = Par::rayon(0);
        let id = IdentityPrecond { dim: n };
        // Started from x0: by default B (the quasi-interpolant P_a = phi(g_a), close to the
        // interpolant as the collocation matrix is close to the identity on smooth data).
        let params = BicgParams { initial_guess: InitialGuessStatus::MaybeNonZero, rel_tolerance: 1e-14, max_iters: 400, ..Default::default() };
        let mut x = Mat::<f64>::from_fn(n, 3, |i, d| x0[i][d]);
        let mut buf = MemBuffer::new(bicgstab_scratch(id, id, a.as_ref(), 3, par));
        let ok = bicgstab(x.as_mut(), id, id, a.as_ref(), b.as_ref(), params, |_| {}, par, MemStack::new(&mut buf)).is_ok();
        let worst = worst_of(&residual(&x));
        if ok && worst / scale < 1e-10 {
            return Ok((collect(&x), worst / scale));
        }
    }
    // Sequential: faer's parallel sparse kernels were measured slower on a loaded 2-core machine.
    let par = Par::Seq;
    let symbolic = factorize_symbolic_lu(a.symbolic(), Default::default()).map_err(|e| fail(format!("sparse LU failed ({e:?})")))?;
    let mut numeric = NumericLu::new();
    let mut buf = MemBuffer::new(symbolic.factorize_numeric_lu_scratch::<f64>(par, Default::default()));
    let lu: LuRef<'_, usize, f64> = symbolic
        .factorize_numeric_lu(&mut numeric, a.as_ref(), par, MemStack::new(&mut buf), Default::default())
        .map_err(|e| fail(format!("singular: the blending functions are linearly dependent at the anchors ({e:?})")))?;
    let mut buf = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(3, par));
    let mut solve_in_place = |m: &mut Mat<f64>| lu.solve_in_place_with_conj(Conj::No, m.as_mut(), par, MemStack::new(&mut buf));
    let mut x = b.clone();
    solve_in_place(&mut x);
    let mut r = residual(&x);
    solve_in_place(&mut r);
    for i in 0..n {
        for c in 0..3 {
            x[(i, c)] += r[(i, c)];
        }
    }
    let worst = worst_of(&residual(&x));
    let out = collect(&x);
    if out.iter().flatten().any(|v| !v.is_finite()) || !(worst / scale < 1e-6) {
        return Err(fail(format!("no accurate solution (relative residual {:.3e}): the blending functions are close to linearly dependent at the anchors", worst / scale)));
    }
    Ok((out, worst / scale))
}

/// A sparse least-squares system A x = b built row by row (compressed rows, the column indices
/// of a row distinct but in any order), so no triplets are sorted.
pub struct RowStack {
    ptr: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    rhs: Vec<f64>,
}

impl RowStack {
    pub fn with_capacity(rows: usize, entries: usize) -> RowStack {
        let mut ptr = Vec::with_capacity(rows + 1);
        ptr.push(0);
        RowStack { ptr, cols: Vec::with_capacity(entries), vals: Vec::with_capacity(entries), rhs: Vec::with_capacity(rows) }
    }

    /// A_rc = v in the row being built.
    #[inline]
    pub fn entry(&mut self, c: usize, v: f64) {
        self.cols.push(c);
        self.vals.push(v);
    }

    /// Ends the row being built with b_r = rhs.
    pub fn end_row(&mut self, rhs: f64) {
        self.rhs.push(rhs);
        self.ptr.push(self.cols.len());
    }

    pub fn rows(&self) -> usize {
        self.rhs.len()
    }
}

/// min |A x - b|_2 for one right-hand side (A with `n` columns), by faer's LSMR from x = 0 with
/// the columns scaled to unit norm, to `tol` of the normal-equations residual or `max_iters`
/// iterations; the minimum-norm solution (in the scaled columns) where A is rank deficient.
pub fn lsmr_solve(a: RowStack, n: usize, tol: f64, max_iters: usize) -> Result<Vec<f64>> {
    let m = a.rows();
    let fail = |what: String| MeccanoError::InvalidInput(format!("the T-spline least-squares system ({m} rows, {n} unknowns): {what}"));
    if a.cols.iter().any(|&c| c >= n) {
        return Err(fail("a column index out of range".into()));
    }
    let mut colnorm = vec![0.0f64; n];
    for (&c, &v) in a.cols.iter().zip(&a.vals) {
        colnorm[c] += v * v;
    }
    let dscale: Vec<f64> = colnorm.iter().map(|&c| if c > 0.0 { 1.0 / c.sqrt() } else { 1.0 }).collect();
    let mut vals = a.vals;
    for (v, &c) in vals.iter_mut().zip(&a.cols) {
        *v *= dscale[c];
    }
    let symbolic = faer::sparse::SymbolicSparseRowMat::<usize>::new_unsorted_checked(m, n, a.ptr, None, a.cols);
    let ad = faer::sparse::SparseRowMat::<usize, f64>::new(symbolic, vals);
    let b = Mat::<f64>::from_fn(m, 1, |i, _| a.rhs[i]);
    let mut x = Mat::<f64>::zeros(n, 1);
    let par = Par::rayon(0);
    let id = IdentityPrecond { dim: n };
    let params = LsmrParams { initial_guess: InitialGuessStatus::Zero, rel_tolerance: tol, max_iters, ..Default::default() };
    let tall = faer::linalg::temp_mat_scratch::<f64>(m, 1);
    let mut buf = MemBuffer::new(StackReq::all_of(&[lsmr_scratch(id, ad.as_ref(), 1, par), tall, tall, tall, tall]));
    // No convergence within the cap still leaves a step that lowers the residual.
    let _ = lsmr(x.as_mut(), id, ad.as_ref(), b.as_ref(), params, |_| {}, par, MemStack::new(&mut buf));
    let out: Vec<f64> = (0..n).map(|i| dscale[i] * x[(i, 0)]).collect();
    if out.iter().any(|v| !v.is_finite()) {
        return Err(fail("LSMR diverged (non-finite step)".into()));
    }
    Ok(out)
}

/// Least squares: X minimising |A X - B|_2 per coordinate (A by rows, more rows than columns,
/// `ncols` unknowns), by faer's LSMR started from `x0` (the interpolant). Returns X and
/// |A^T (A X - B)| relative to |A^T (A x0 - B)| (the normal-equations residual LSMR reduces).
/// Unknowns with `fixed[a]` keep their value from `x0` (`fixed` empty: none fixed). LSMR stops at
/// `tol` of the normal-equations residual.
pub fn least_squares(rows: &Rows, rhs: &[Point3], ncols: usize, x0: &[Point3], fixed: &[bool], tol: f64) -> Result<(Vec<Point3>, f64)> {
    let m = rows.len();
    let triplets: Vec<Triplet<usize, usize, f64>> =
        rows.iter().enumerate().flat_map(|(r, row)| row.iter().map(move |&(c, v)| Triplet::new(r, c as usize, v))).collect();
    let fail = |what: String| MeccanoError::InvalidInput(format!("the T-spline least-squares system ({m} rows, {ncols} functions): {what}"));
    // Columns scaled to unit norm (Jacobi on the normal equations) for LSMR: A D y = b, x = D y.
    let mut colnorm = vec![0.0f64; ncols];
    for t in &triplets {
        colnorm[t.col] += t.val * t.val;
    }
    let dscale: Vec<f64> = colnorm.iter().map(|&c| if c > 0.0 { 1.0 / c.sqrt() } else { 1.0 }).collect();
    let free = |c: usize| fixed.get(c).is_none_or(|&f| !f);
    let scaled: Vec<Triplet<usize, usize, f64>> = triplets.iter().filter(|t| free(t.col)).map(|t| Triplet::new(t.row, t.col, t.val * dscale[t.col])).collect();
    let ad = faer::sparse::SparseRowMat::<usize, f64>::try_new_from_triplets(m, ncols, &scaled).map_err(|e| fail(format!("cannot assemble ({e:?})")))?;
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(m, ncols, &triplets).map_err(|e| fail(format!("cannot assemble ({e:?})")))?;
    let b = Mat::<f64>::from_fn(m, 3, |i, d| rhs[i][d]);
    let mut x = Mat::<f64>::from_fn(ncols, 3, |i, d| x0[i][d]);
    let normal_residual = |x: &Mat<f64>| {
        let r = &b - &a * x;
        let mut atr = a.as_ref().transpose() * &r;
        for c in (0..ncols).filter(|&c| !free(c)) {
            atr.row_mut(c).fill(0.0);
        }
        atr.norm_l2()
    };
    let start = normal_residual(&x);
    if start == 0.0 {
        return Ok((x0.to_vec(), 0.0));
    }
    // The correction dX solves min |A dX - R0|, R0 the interpolant's residual.
    let r0 = &b - &a * &x;
    let mut dx = Mat::<f64>::zeros(ncols, 3);
    let par = Par::rayon(0);
    let id = IdentityPrecond { dim: ncols };
    // 1e-3 of the normal-equations residual: on the bunny's 45k functions, 53 iterations, and
    // the fit at the nodes agrees with a 1e-10 solve to 4 digits (measured).
    let params = LsmrParams { initial_guess: InitialGuessStatus::Zero, rel_tolerance: tol, max_iters: 4000, ..Default::default() };
    // faer 0.24's lsmr_scratch undercounts the m x k temporaries of a tall system; add them.
    let tall = faer::linalg::temp_mat_scratch::<f64>(m, 3);
    let mut buf = MemBuffer::new(StackReq::all_of(&[lsmr_scratch(id, ad.as_ref(), 3, par), tall, tall, tall, tall]));
    // No convergence within the iteration cap still leaves a correction that lowers the residual.
    let _ = lsmr(dx.as_mut(), id, ad.as_ref(), r0.as_ref(), params, |_| {}, par, MemStack::new(&mut buf));
    for i in 0..ncols {
        for d in 0..3 {
            x[(i, d)] += dscale[i] * dx[(i, d)];
        }
    }
    let out: Vec<Point3> = (0..ncols).map(|i| [x[(i, 0)], x[(i, 1)], x[(i, 2)]]).collect();
    if out.iter().flatten().any(|v| !v.is_finite()) {
        return Err(fail("LSMR diverged (non-finite control points)".into()));
    }
    Ok((out, normal_residual(&x) / start))
}
