//! Relocation of inner nodes after the boundary nodes are mapped onto the surface: the inner
//! displacement is the discrete harmonic extension of the boundary displacement, with the P1
//! finite-element Laplacian of the mesh before the move (in the meccano). The graph Laplacian
//! (every edge weight 1) decays over a number of edges, not a distance: on a graded meccano
//! mesh the whole boundary motion was taken up by the few thin layers of small elements at
//! the surface, which came out crushed (nefertiti, 2e-8: 4,988 of 64,590 inverted after the
//! relocation).
//!
//! The mapped mesh is tangled near the boundary; moving inner nodes by a smooth extension of
//! the boundary motion undoes most of it before the optimizer starts (paper, Section 2).

use crate::error::{MeccanoError, Result};
use crate::geometry::{cross, dot, sub, Point3};
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};

/// Harmonic extension of a boundary displacement into the mesh.
///
/// Inputs:
///   points    #P by 3, the node positions before the move (e.g. in the meccano)
///   tets      #T by 4, indices into points
///   target    #P by 3, the new positions; only the entries of fixed nodes are read
///   fixed     #P bools, true for nodes whose new position is prescribed (the boundary)
/// Output: #P by 3 positions, equal to `target` on fixed nodes; every free node moves by the
/// solution u of  sum_{j ~ i} w_ij (u_i - u_j) = 0, w_ij = -integral of grad phi_i . grad phi_j
/// over the mesh at `points` (P1 stiffness; the cotangent weights in 3-D).
///
/// A free node with no path to a fixed node makes the system singular: that is an error
/// (a disconnected piece of mesh), not a silent zero.
pub fn harmonic_relocation(points: &[Point3], tets: &[[u32; 4]], target: &[Point3], fixed: &[bool]) -> Result<Vec<Point3>> {
    relocation_solved_by(points, tets, target, fixed, DIRECT_MAX_UNKNOWNS)
}

/// [`harmonic_relocation`] with the direct solver up to `direct_max` free nodes, CG above.
fn relocation_solved_by(points: &[Point3], tets: &[[u32; 4]], target: &[Point3], fixed: &[bool], direct_max: usize) -> Result<Vec<Point3>> {
    let n = points.len();
    if target.len() != n || fixed.len() != n {
        return Err(MeccanoError::BadShape { what: "target and fixed", expected: format!("{n} rows"), got: format!("{} and {}", target.len(), fixed.len()) });
    }
    let weighted = stiffness_weights(points, tets)?;
    let edges: Vec<(u32, u32)> = weighted.iter().map(|&(a, b, _)| (a, b)).collect();

    if let Some(v) = first_unreachable_free_node(n, &edges, fixed) {
        return Err(MeccanoError::InvalidInput(format!(
            "inner-node relocation: node {v} at {:?} is not connected to the boundary through mesh edges",
            points[v]
        )));
    }
    // Free nodes are numbered 0..m in the system.
    let mut slot = vec![u32::MAX; n];
    let mut m = 0usize;
    for i in 0..n {
        if !fixed[i] {
            slot[i] = m as u32;
            m += 1;
        }
    }
    let mut out = points.to_vec();
    for i in 0..n {
        if fixed[i] {
            out[i] = target[i];
        }
    }
    if m == 0 {
        return Ok(out);
    }
    let disp = |i: usize| [0, 1, 2].map(|k| target[i][k] - points[i][k]);
    let mut trip = Vec::with_capacity(2 * edges.len() + m);
    let mut degree = vec![0.0f64; m];
    let mut rhs = Mat::<f64>::zeros(m, 3);
    for &(a, b, w) in &weighted {
        let (a, b) = (a as usize, b as usize);
        for (i, j) in [(a, b), (b, a)] {
            if fixed[i] {
                continue;
            }
            let si = slot[i] as usize;
            degree[si] += w;
            if fixed[j] {
                let d = disp(j);
                for k in 0..3 {
                    rhs[(si, k)] += w * d[k];
                }
            } else if i < j {
                // Lower triangle only: the Cholesky factorization reads one side.
                trip.push(Triplet::new(slot[j] as usize, si, -w));
            }
        }
    }
    for (s, &d) in degree.iter().enumerate() {
        trip.push(Triplet::new(s, s, d));
    }
    let u = if m <= direct_max { solve_direct(m, &trip, &rhs)? } else { solve_cg(m, &trip, &degree, &rhs)? };
    for i in 0..n {
        if !fixed[i] {
            let s = slot[i] as usize;
            out[i] = [0, 1, 2].map(|k| points[i][k] + u[(s, k)]);
        }
    }
    if out.iter().any(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(MeccanoError::InvalidInput("inner-node relocation produced non-finite positions".into()));
    }
    Ok(out)
}

/// Above this many free nodes the Laplacian is solved by conjugate gradients: the Cholesky
/// factor of a 3-D mesh Laplacian fills in as n^(4/3) (nefertiti, uniform level 19, 520k free
/// nodes: 7.6 GB and 7 minutes on 2 cores), while each CG iteration costs one product.
/// Below it the factorization is fast and exact.
const DIRECT_MAX_UNKNOWNS: usize = 150_000;

/// The system from its lower triangle (with the diagonal) by sparse Cholesky.
fn solve_direct(m: usize, lower: &[Triplet<usize, usize, f64>], rhs: &Mat<f64>) -> Result<Mat<f64>> {
    let lap = SparseColMat::<usize, f64>::try_new_from_triplets(m, m, lower)
        .map_err(|e| MeccanoError::InvalidInput(format!("relocation system: {e:?}")))?;
    let llt = lap
        .sp_cholesky(Side::Lower)
        .map_err(|e| MeccanoError::InvalidInput(format!("inner-node relocation: factorization failed ({e:?})")))?;
    Ok(llt.solve(rhs))
}

/// The system from its lower triangle by conjugate gradients on the diagonally scaled matrix
/// D^-1/2 L D^-1/2 (Jacobi preconditioning, which also absorbs the grading of the mesh's sizes),
/// to a relative residual of 1e-10.
fn solve_cg(m: usize, lower: &[Triplet<usize, usize, f64>], diag: &[f64], rhs: &Mat<f64>) -> Result<Mat<f64>> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::matrix_free::conjugate_gradient::{conjugate_gradient, conjugate_gradient_scratch, CgParams};
    use faer::matrix_free::{IdentityPrecond, InitialGuessStatus};
    use faer::Par;
    let s: Vec<f64> = diag.iter().map(|d| 1.0 / d.sqrt()).collect();
    let mut full = Vec::with_capacity(2 * lower.len());
    for t in lower {
        let v = t.val * s[t.row] * s[t.col];
        full.push(Triplet::new(t.row, t.col, v));
        if t.row != t.col {
            full.push(Triplet::new(t.col, t.row, v));
        }
    }
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(m, m, &full)
        .map_err(|e| MeccanoError::InvalidInput(format!("relocation system: {e:?}")))?;
    let a = SymmetricRows::new(a);
    let b = Mat::<f64>::from_fn(m, rhs.ncols(), |i, k| rhs[(i, k)] * s[i]);
    let mut y = Mat::<f64>::zeros(m, rhs.ncols());
    let id = IdentityPrecond { dim: m };
    // The vector updates serial, the products in parallel by rows (`SymmetricRows`): the mesh
    // must not depend on the thread count.
    let par = Par::Seq;
    // MaybeNonZero with y = 0: faer 0.24 leaves the residual unset for a Zero initial guess.
    let params = CgParams { initial_guess: InitialGuessStatus::MaybeNonZero, rel_tolerance: 1e-10, max_iters: 100_000, ..Default::default() };
    let mut buf = MemBuffer::new(conjugate_gradient_scratch(id, &a, rhs.ncols(), par));
    conjugate_gradient(y.as_mut(), id, &a, b.as_ref(), params, |_| {}, par, MemStack::new(&mut buf))
        .map_err(|e| MeccanoError::InvalidInput(format!("inner-node relocation: conjugate gradients failed ({e:?})")))?;
    Ok(Mat::<f64>::from_fn(m, rhs.ncols(), |i, k| y[(i, k)] * s[i]))
}

/// A symmetric sparse matrix applied row by row in parallel: its columns (CSC) are its rows.
/// Each row's sum runs over its entries in one fixed order, so the product has the same bits
/// whatever the number of threads. The product is most of a CG iteration, and faer's own sparse
/// product is serial (nefertiti at 6.3M tetrahedra, 1M free nodes: the relocation ran on one core).
#[derive(Debug)]
struct SymmetricRows {
    a: SparseColMat<usize, f64>,
}

impl SymmetricRows {
    fn new(a: SparseColMat<usize, f64>) -> SymmetricRows {
        SymmetricRows { a }
    }
}

impl faer::matrix_free::LinOp<f64> for SymmetricRows {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: faer::Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.a.nrows()
    }
    fn ncols(&self) -> usize {
        self.a.ncols()
    }
    fn apply(&self, mut out: faer::MatMut<'_, f64>, rhs: faer::MatRef<'_, f64>, _par: faer::Par, _stack: &mut faer::dyn_stack::MemStack) {
        use rayon::prelude::*;
        let (ptr, idx, val) = (self.a.symbolic().col_ptr(), self.a.symbolic().row_idx(), self.a.val());
        let k = rhs.ncols();
        for c0 in (0..k).step_by(3) {
            let cols = (k - c0).min(3);
            let rows: Vec<[f64; 3]> = (0..self.a.nrows())
                .into_par_iter()
                .with_min_len(4096)
                .map(|i| {
                    let mut acc = [0.0; 3];
                    for p in ptr[i]..ptr[i + 1] {
                        for c in 0..cols {
                            acc[c] += val[p] * rhs[(idx[p], c0 + c)];
                        }
                    }
                    acc
                })
                .collect();
            for (i, r) in rows.iter().enumerate() {
                for c in 0..cols {
                    out[(i, c0 + c)] = r[c];
                }
            }
        }
    }
    fn conj_apply(&self, out: faer::MatMut<'_, f64>, rhs: faer::MatRef<'_, f64>, par: faer::Par, stack: &mut faer::dyn_stack::MemStack) {
        self.apply(out, rhs, par, stack);
    }
}

/// The mesh's edges with their P1 stiffness weights w_ab = -K_ab (sorted, each once).
/// Errors on a degenerate tetrahedron (its gradients do not exist).
fn stiffness_weights(points: &[Point3], tets: &[[u32; 4]]) -> Result<Vec<(u32, u32, f64)>> {
    let mut entries: Vec<(u32, u32, f64)> = Vec::with_capacity(6 * tets.len());
    for (t, tet) in tets.iter().enumerate() {
        let x = tet.map(|v| points[v as usize]);
        let e = [1, 2, 3].map(|i| sub(x[i], x[0]));
        let det = dot(e[0], cross(e[1], e[2]));
        if !(det.abs() > 0.0) || !det.is_finite() {
            return Err(MeccanoError::InvalidInput(format!("inner-node relocation: tetrahedron {t} is degenerate in the meccano")));
        }
        // Gradients of the barycentric functions: rows of the inverse of [e1 e2 e3]^T.
        let g1 = cross(e[1], e[2]).map(|c| c / det);
        let g2 = cross(e[2], e[0]).map(|c| c / det);
        let g3 = cross(e[0], e[1]).map(|c| c / det);
        let g0 = [0, 1, 2].map(|k| -(g1[k] + g2[k] + g3[k]));
        let g = [g0, g1, g2, g3];
        let vol = det.abs() / 6.0;
        for (i, j) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
            let (a, b) = (tet[i].min(tet[j]), tet[i].max(tet[j]));
            entries.push((a, b, -vol * dot(g[i], g[j])));
        }
    }
    entries.sort_unstable_by(|x, y| (x.0, x.1).cmp(&(y.0, y.1)));
    let mut out: Vec<(u32, u32, f64)> = Vec::with_capacity(entries.len() / 4);
    for (a, b, w) in entries {
        match out.last_mut() {
            Some(last) if last.0 == a && last.1 == b => last.2 += w,
            _ => out.push((a, b, w)),
        }
    }
    Ok(out)
}

/// A free node that no chain of edges links to a fixed node (the system would be singular).
fn first_unreachable_free_node(n: usize, edges: &[(u32, u32)], fixed: &[bool]) -> Option<usize> {
    let mut start = vec![0usize; n + 1];
    for &(a, b) in edges {
        start[a as usize + 1] += 1;
        start[b as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut adj = vec![0u32; start[n]];
    for &(a, b) in edges {
        adj[fill[a as usize]] = b;
        fill[a as usize] += 1;
        adj[fill[b as usize]] = a;
        fill[b as usize] += 1;
    }
    let mut seen = fixed.to_vec();
    let mut stack: Vec<usize> = (0..n).filter(|&i| fixed[i]).collect();
    while let Some(v) = stack.pop() {
        for &w in &adj[start[v]..start[v + 1]] {
            if !seen[w as usize] {
                seen[w as usize] = true;
                stack.push(w as usize);
            }
        }
    }
    seen.iter().position(|&s| !s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: u32) -> (Vec<Point3>, Vec<[u32; 4]>, Vec<bool>) {
        let cube: [[u32; 4]; 6] = [[0, 1, 3, 7], [0, 3, 2, 7], [0, 2, 6, 7], [0, 6, 4, 7], [0, 4, 5, 7], [0, 5, 1, 7]];
        let id = |i: u32, j: u32, k: u32| (i * (n + 1) + j) * (n + 1) + k;
        let mut tets = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let corner = |c: u32| id(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                    tets.extend(cube.iter().map(|t| t.map(corner)));
                }
            }
        }
        let mut pts = Vec::new();
        let mut fixed = Vec::new();
        for i in 0..=n {
            for j in 0..=n {
                for k in 0..=n {
                    pts.push([i, j, k].map(|c| c as f64 / n as f64));
                    fixed.push([i, j, k].iter().any(|&c| c == 0 || c == n));
                }
            }
        }
        (pts, tets, fixed)
    }

    #[test]
    fn affine_boundary_motion_is_reproduced_exactly_inside() {
        // The graph Laplacian of a Kuhn grid reproduces affine maps: every inner node's
        // neighbours are symmetric about it.
        let (pts, tets, fixed) = grid(5);
        let f = |p: Point3| [2.0 * p[0] + 0.3 * p[1] + 1.0, -p[1] + 0.5 * p[2], 0.2 * p[0] + 3.0 * p[2] - 2.0];
        let target: Vec<Point3> = pts.iter().map(|&p| f(p)).collect();
        let out = harmonic_relocation(&pts, &tets, &target, &fixed).unwrap();
        for (o, t) in out.iter().zip(&target) {
            for k in 0..3 {
                assert!((o[k] - t[k]).abs() < 1e-10);
            }
        }
    }

    #[test]
    fn inner_nodes_follow_a_spherical_boundary_and_stay_inside() {
        let (pts, tets, fixed) = grid(6);
        let target: Vec<Point3> = pts
            .iter()
            .map(|&p| {
                let c = p.map(|x| x - 0.5);
                let r = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt().max(1e-300);
                c.map(|x| 0.5 * x / r)
            })
            .collect();
        let out = harmonic_relocation(&pts, &tets, &target, &fixed).unwrap();
        for (i, o) in out.iter().enumerate() {
            let r = (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt();
            if fixed[i] {
                assert!((r - 0.5).abs() < 1e-12);
            } else {
                assert!(r < 0.5, "node {i} left the ball: r = {r}");
            }
        }
    }

    #[test]
    fn conjugate_gradients_agree_with_the_factorization() {
        let (pts, tets, fixed) = grid(7);
        let target: Vec<Point3> = pts.iter().map(|&p| [p[0] + 0.2 * (3.0 * p[1]).sin(), p[1] * (1.0 + 0.3 * p[2]), p[2] - 0.1 * p[0] * p[0]]).collect();
        let direct = relocation_solved_by(&pts, &tets, &target, &fixed, usize::MAX).unwrap();
        let cg = relocation_solved_by(&pts, &tets, &target, &fixed, 0).unwrap();
        let worst = direct.iter().zip(&cg).flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs())).fold(0.0, f64::max);
        assert!(worst < 1e-9, "CG differs from Cholesky by {worst}");
        assert!(direct.iter().zip(&pts).any(|(a, p)| (a[0] - p[0]).abs() > 1e-3), "the test must move the inner nodes");
    }

    /// The CG relocation is the same, bit for bit, on 1 and 2 threads (its product runs in
    /// parallel by rows), and its product is the matrix's.
    #[test]
    fn conjugate_gradients_do_not_depend_on_the_thread_count() {
        // 6,859 free nodes: more than one parallel chunk of rows.
        let (pts, tets, fixed) = grid(20);
        let target: Vec<Point3> = pts.iter().map(|&p| [p[0] + 0.2 * (3.0 * p[1]).sin(), p[1] * (1.0 + 0.3 * p[2]), p[2] - 0.1 * p[0] * p[0]]).collect();
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| relocation_solved_by(&pts, &tets, &target, &fixed, 0).unwrap())
        };
        assert_eq!(on(1), on(2));
        let n = 50;
        let mut trip = Vec::new();
        for i in 0..n {
            trip.push(Triplet::new(i, i, 4.0 + i as f64 * 0.01));
            for j in [i + 1, i + 7] {
                if j < n {
                    let v = -0.3 - 0.001 * (i * j) as f64;
                    trip.push(Triplet::new(i, j, v));
                    trip.push(Triplet::new(j, i, v));
                }
            }
        }
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip).unwrap();
        let x = Mat::<f64>::from_fn(n, 4, |i, k| ((i * 3 + k) as f64).sin());
        let want = a.to_dense() * &x;
        let mut got = Mat::<f64>::zeros(n, 4);
        let mut buf = faer::dyn_stack::MemBuffer::new(faer::dyn_stack::StackReq::EMPTY);
        faer::matrix_free::LinOp::apply(&SymmetricRows::new(a), got.as_mut(), x.as_ref(), faer::Par::Seq, faer::dyn_stack::MemStack::new(&mut buf));
        let worst = (0..n).flat_map(|i| (0..4).map(move |k| (i, k))).map(|(i, k)| (want[(i, k)] - got[(i, k)]).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-13, "{worst}");
    }

    #[test]
    fn disconnected_free_nodes_are_an_error() {
        let pts = vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let tets = vec![[0, 1, 2, 3]];
        let e = harmonic_relocation(&pts, &tets, &pts, &[false; 4]).unwrap_err();
        assert!(e.to_string().contains("not connected"), "{e}");
    }
}
