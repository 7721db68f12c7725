//! Safeguarded Newton minimisation of one node's objective in N = 3 (a free inner node) or
//! N = 2 (a boundary node sliding in its surface parameter) unknowns.
//!
//! Each iteration: the Hessian is shifted by tau I until its Cholesky factorisation exists
//! (so the step is a descent direction even where the objective is not convex), the step is
//! capped at a fraction of the local edge length, and an Armijo backtracking line search that
//! also asks the caller's `admissible` test (exact validity, quality floor) picks the length.
//! A step that finds no admissible decrease leaves the node where it is: the objective never
//! goes up and an admissible position never becomes inadmissible.

/// Settings of the per-node solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Newton iterations per node visit (one is cheapest overall: the sweeps are Gauss-Seidel
    /// anyway, and on a 451k-element TetGen mesh 1 and 4 gave the same quality after 5 sweeps).
    pub max_iterations: usize,
    /// Largest step, as a fraction of the node's mean edge length.
    pub max_step_fraction: f64,
    /// Armijo sufficient-decrease constant.
    pub armijo: f64,
    /// Step halvings before a search gives up.
    pub max_halvings: usize,
    /// Stop iterating once a step is shorter than this fraction of the mean edge length.
    pub step_tolerance: f64,
    /// ... or once a step lowers the objective by less than this fraction of its value.
    pub decrease_tolerance: f64,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions { max_iterations: 1, max_step_fraction: 0.5, armijo: 1e-4, max_halvings: 30, step_tolerance: 1e-9, decrease_tolerance: 1e-9 }
    }
}

/// What a node's objective offers the solver at a point y (N unknowns).
pub trait LocalProblem<const N: usize> {
    /// Value, gradient and Hessian; None where the objective is infinite.
    fn eval(&self, y: &[f64; N]) -> Option<(f64, [f64; N], [[f64; N]; N])>;
    /// Value only; None where infinite or outside the domain.
    fn value(&self, y: &[f64; N]) -> Option<f64>;
    /// Whether y may be accepted (besides decreasing the value).
    fn admissible(&self, y: &[f64; N]) -> bool;
    /// Physical length of the step d taken at y (for the step cap and the stopping test).
    fn step_length(&self, y: &[f64; N], d: &[f64; N]) -> f64;
}

/// Result of one node visit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalResult<const N: usize> {
    pub y: [f64; N],
    /// Objective before and after.
    pub start_value: f64,
    pub value: f64,
    /// Physical distance moved.
    pub moved: f64,
}

/// Cholesky solve of (H + tau I) d = -g with the smallest tau of a short geometric sequence
/// that makes the matrix numerically positive definite. None if g or H is not finite.
pub fn modified_newton_step<const N: usize>(g: &[f64; N], h: &[[f64; N]; N]) -> Option<[f64; N]> {
    // The shift is measured in the Hessian's own units (1/length^2 for a node's position):
    // mixing in the gradient's (1/length) made the step depend on the model's units.
    let h_max = (0..N).map(|i| h[i][i].abs()).fold(0.0, f64::max);
    let scale = if h_max > 0.0 { h_max } else { g.iter().map(|v| v.abs()).fold(0.0, f64::max) }.max(1e-300);
    if !scale.is_finite() {
        return None;
    }
    let mut tau = 0.0;
    for _ in 0..40 {
        if let Some(d) = cholesky_solve(h, tau, g) {
            return Some(d);
        }
        tau = if tau == 0.0 { 1e-8 * scale } else { tau * 10.0 };
    }
    None
}

fn cholesky_solve<const N: usize>(h: &[[f64; N]; N], tau: f64, g: &[f64; N]) -> Option<[f64; N]> {
    let mut l = [[0.0; N]; N];
    let diag_max = (0..N).map(|i| h[i][i].abs()).fold(0.0, f64::max) + tau;
    for i in 0..N {
        for j in 0..=i {
            let mut s = 0.5 * (h[i][j] + h[j][i]) + if i == j { tau } else { 0.0 };
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                // A pivot this small relative to the diagonal means "not safely positive definite".
                if !(s > 1e-12 * diag_max) {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut z = [0.0; N];
    for i in 0..N {
        let mut s = -g[i];
        for k in 0..i {
            s -= l[i][k] * z[k];
        }
        z[i] = s / l[i][i];
    }
    let mut d = [0.0; N];
    for i in (0..N).rev() {
        let mut s = z[i];
        for k in i + 1..N {
            s -= l[k][i] * d[k];
        }
        d[i] = s / l[i][i];
    }
    d.iter().all(|v| v.is_finite()).then_some(d)
}

/// Minimise a node's objective from y0.
///
/// Inputs:
///   problem      the node's objective and admissibility test
///   y0           starting unknowns (assumed admissible, or the node is left alone)
///   edge_length  the node's mean edge length (sets the step cap)
/// Output: the final unknowns, the objective before and after, and the distance moved.
pub fn minimise<const N: usize, P: LocalProblem<N>>(problem: &P, y0: [f64; N], edge_length: f64, opts: &NewtonOptions) -> LocalResult<N> {
    minimise_from(problem, y0, problem.eval(&y0), edge_length, opts)
}

/// [`minimise`] with `problem.eval(&y0)` given (the caller evaluated it already).
pub fn minimise_from<const N: usize, P: LocalProblem<N>>(problem: &P, y0: [f64; N], first: Option<(f64, [f64; N], [[f64; N]; N])>, edge_length: f64, opts: &NewtonOptions) -> LocalResult<N> {
    let mut y = y0;
    let Some((mut f, mut g, mut h)) = first else {
        return LocalResult { y, start_value: f64::INFINITY, value: f64::INFINITY, moved: 0.0 };
    };
    let start_value = f;
    let cap = opts.max_step_fraction * edge_length;
    for it in 0..opts.max_iterations {
        if it > 0 {
            // The value at y is known from the line search; the derivatives are needed only
            // when another iteration follows.
            let Some((_, gn, hn)) = problem.eval(&y) else { break };
            g = gn;
            h = hn;
        }
        let Some(mut d) = modified_newton_step(&g, &h) else { break };
        let len = problem.step_length(&y, &d);
        if !(len > 0.0) || !len.is_finite() {
            break;
        }
        if len > cap {
            d.iter_mut().for_each(|v| *v *= cap / len);
        }
        let slope: f64 = (0..N).map(|i| g[i] * d[i]).sum();
        if !(slope < 0.0) {
            break;
        }
        let mut t = 1.0;
        let mut accepted = None;
        for _ in 0..=opts.max_halvings {
            let mut trial = y;
            (0..N).for_each(|i| trial[i] += t * d[i]);
            if let Some(ft) = problem.value(&trial) {
                if ft <= f + opts.armijo * t * slope && problem.admissible(&trial) {
                    accepted = Some((trial, ft));
                    break;
                }
            }
            t *= 0.5;
        }
        let Some((next, ft)) = accepted else { break };
        let step: [f64; N] = std::array::from_fn(|i| next[i] - y[i]);
        let moved = problem.step_length(&y, &step);
        let gain = f - ft;
        y = next;
        f = ft;
        if moved < opts.step_tolerance * edge_length || gain <= opts.decrease_tolerance * f.abs() {
            break;
        }
    }
    let moved = problem.step_length(&y0, &std::array::from_fn(|i| y[i] - y0[i]));
    LocalResult { y, start_value, value: f, moved }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock-like valley with a barrier x < 2: tests descent, admissibility and the cap.
    struct Valley;
    impl LocalProblem<2> for Valley {
        fn eval(&self, y: &[f64; 2]) -> Option<(f64, [f64; 2], [[f64; 2]; 2])> {
            let (x, z) = (y[0], y[1]);
            let f = self.value(y)?;
            let g = [-2.0 * (1.0 - x) - 40.0 * x * (z - x * x), 20.0 * (z - x * x)];
            let h = [[2.0 - 40.0 * z + 120.0 * x * x, -40.0 * x], [-40.0 * x, 20.0]];
            Some((f, g, h))
        }
        fn value(&self, y: &[f64; 2]) -> Option<f64> {
            let (x, z) = (y[0], y[1]);
            Some((1.0 - x).powi(2) + 10.0 * (z - x * x).powi(2))
        }
        fn admissible(&self, y: &[f64; 2]) -> bool {
            y[0] < 2.0
        }
        fn step_length(&self, _y: &[f64; 2], d: &[f64; 2]) -> f64 {
            (d[0] * d[0] + d[1] * d[1]).sqrt()
        }
    }

    #[test]
    fn converges_on_a_nonconvex_valley() {
        let opts = NewtonOptions { max_iterations: 100, ..Default::default() };
        let r = minimise(&Valley, [-1.2, 1.0], 1.0, &opts);
        assert!(r.value < 1e-10, "{r:?}");
        assert!((r.y[0] - 1.0).abs() < 1e-5 && (r.y[1] - 1.0).abs() < 1e-5);
        assert!(r.value <= r.start_value);
    }

    #[test]
    fn step_cap_limits_each_iteration() {
        let opts = NewtonOptions { max_iterations: 1, max_step_fraction: 0.5, ..Default::default() };
        let r = minimise(&Valley, [-1.2, 1.0], 0.1, &opts);
        assert!(r.moved <= 0.05 + 1e-12, "{r:?}");
        assert!(r.value < r.start_value);
    }

    #[test]
    fn indefinite_hessian_still_gives_descent() {
        let g = [1.0, -2.0];
        let h = [[-3.0, 0.5], [0.5, 1.0]];
        let d = modified_newton_step(&g, &h).unwrap();
        assert!(g[0] * d[0] + g[1] * d[1] < 0.0);
    }
}
