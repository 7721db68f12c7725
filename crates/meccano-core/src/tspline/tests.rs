//! Properties of the T-spline engine: basis, extraction, fit, input checks.

use super::basis::{blend, bspline};
use super::bezier::bezier_cell;
use super::jacobian::cell_jacobian;
use super::repair::{tspline_of_mesh, Options};
use super::tmesh::{snap, TMesh, MAX_LEVEL};
use super::*;

/// A small deterministic generator (xorshift) for sample points.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn point(&mut self) -> Point3 {
        [self.next(), self.next(), self.next()]
    }
}

/// An adaptive, 0-balanced T-mesh with T-junctions: refined around a few points.
fn adaptive() -> TMesh {
    let mut tm = TMesh::uniform(2);
    let pts = [snap([0.3, 0.61, 0.2], 6), snap([0.9, 0.1, 0.85], 5), snap([0.52, 0.48, 0.5], 4)];
    tm.subdivide_around(&pts, MAX_LEVEL);
    tm.balance();
    tm
}

#[test]
fn rational_basis_is_a_partition_of_unity_on_an_adaptive_tmesh() {
    let ts = TSpline::new(adaptive());
    assert!(ts.tmesh.max_face_jump() == 1);
    let mut rng = Rng(7);
    let mut worst_plain: f64 = 0.0;
    for _ in 0..2000 {
        let x = rng.point();
        let r = ts.basis_at(x);
        let s: f64 = r.iter().map(|p| p.1).sum();
        assert!((s - 1.0).abs() < 1e-12, "sum R = {s}");
        assert!(r.iter().all(|p| p.1 >= 0.0));
        // The candidate list holds every function that does not vanish at x.
        let all: f64 = (0..ts.knots.len()).map(|a| blend(&ts.knots[a], x)).sum();
        let listed: f64 = ts.leaf_funcs[ts.leaf_of(x)].iter().map(|&a| blend(&ts.knots[a as usize], x)).sum();
        assert!((all - listed).abs() < 1e-14);
        worst_plain = worst_plain.max((all - 1.0).abs());
    }
    // Unnormalised, T-junctions break the partition of unity (why the paper divides by sum B).
    assert!(worst_plain > 1e-6, "{worst_plain}");
}

/// The global open cubic B-spline basis by Cox-de Boor on the whole knot vector.
fn global_basis(knots: &[f64], j: usize, x: f64) -> f64 {
    let mut t = [0.0; 5];
    t.copy_from_slice(&knots[j..j + 5]);
    bspline(&t, x).0
}

#[test]
fn uniform_octree_basis_is_the_tensor_product_bspline() {
    let ts = TSpline::new(TMesh::uniform(2));
    let n = 4;
    let open: Vec<f64> = [0.0; 3].into_iter().chain((0..=n).map(|i| i as f64 / n as f64)).chain([1.0; 3]).collect();
    let m = n + 3;
    // Each function's knot vectors are consecutive windows of the open vector.
    let index = |k: &[f64; 5]| (0..m).find(|&j| open[j..j + 5] == k[..]).expect("a window of the open knot vector");
    let mut rng = Rng(3);
    for _ in 0..300 {
        let x = rng.point();
        // The full tensor product sum_ijk N_i N_j N_k = 1 and each B_a equals its N_i N_j N_k.
        for (a, kv) in ts.knots.iter().enumerate() {
            let (i, j, k) = (index(&kv[0]), index(&kv[1]), index(&kv[2]));
            let tensor = global_basis(&open, i, x[0]) * global_basis(&open, j, x[1]) * global_basis(&open, k, x[2]);
            assert!((blend(&ts.knots[a], x) - tensor).abs() < 1e-14);
        }
        let s: f64 = ts.knots.iter().map(|kv| blend(kv, x)).sum();
        assert!((s - 1.0).abs() < 1e-13);
    }
    assert_eq!(ts.knots.len(), m * m * m);
}

#[test]
fn bezier_extraction_reproduces_the_tspline() {
    let mut ts = TSpline::new(adaptive());
    let mut rng = Rng(11);
    for p in ts.control.iter_mut() {
        *p = [rng.next(), rng.next() * 2.0 - 1.0, 5.0 * rng.next()];
    }
    let elements = ts.extraction();
    assert!(elements.len() >= ts.leaves.len());
    let vol: f64 = elements.iter().map(|e| (0..3).map(|d| e.hi[d] - e.lo[d]).product::<f64>()).sum();
    assert!((vol - 1.0).abs() < 1e-12, "elements tile the cube");
    let mut worst: f64 = 0.0;
    for e in elements.iter().step_by(3) {
        let c = bezier_cell(e, &ts.control);
        for _ in 0..4 {
            let s = rng.point();
            let x: Point3 = [0, 1, 2].map(|d| e.lo[d] + s[d] * (e.hi[d] - e.lo[d]));
            let (y, _) = c.eval(s);
            let z = ts.evaluate(x);
            worst = worst.max((0..3).map(|d| (y[d] - z[d]).abs()).fold(0.0, f64::max));
        }
        assert!(c.weights.iter().all(|&w| w > 0.0));
    }
    assert!(worst < 1e-12, "{worst}");
}

#[test]
fn an_affine_map_is_reproduced_exactly_on_a_uniform_octree() {
    let f = |p: Point3| [3.0 * p[0] + 0.5 * p[1] - 2.0, p[1] + 0.25 * p[2] + 10.0, 7.0 * p[2] + 0.1 * p[0]];
    let mut ts = TSpline::new(TMesh::uniform(3));
    let target: Vec<Point3> = ts.interpolation_points().into_iter().map(f).collect();
    let res = ts.interpolate(&target).unwrap();
    assert!(res < 1e-12);
    let mut rng = Rng(5);
    for _ in 0..500 {
        let x = rng.point();
        let (y, e) = (ts.evaluate(x), f(x));
        assert!((0..3).all(|d| (y[d] - e[d]).abs() < 1e-12), "{x:?}");
    }
    // Its Jacobian is the affine map's everywhere: scaled Jacobian is constant and positive.
    let elements = ts.extraction();
    let c = bezier_cell(&elements[17], &ts.control);
    let j = cell_jacobian(&c);
    assert!(j.det_min > 0.0 && (j.sj_min - j.sj_centre).abs() < 1e-12);
}

/// Six Kuhn tetrahedra of the unit cube, refined once by splitting at the centre, as a
/// parametric mesh; the physical nodes by `f`.
fn kuhn_mesh(f: impl Fn(Point3) -> Point3) -> (Vec<Point3>, Vec<Point3>, Vec<[u32; 4]>) {
    let param: Vec<Point3> = (0..8).map(|n| [(n & 1) as f64, ((n >> 1) & 1) as f64, ((n >> 2) & 1) as f64]).collect();
    let tets = vec![[0, 1, 3, 7], [0, 5, 1, 7], [0, 3, 2, 7], [0, 2, 6, 7], [0, 4, 5, 7], [0, 6, 4, 7]];
    let phys = param.iter().map(|&p| f(p)).collect();
    (param, phys, tets)
}

#[test]
fn bad_inputs_are_typed_errors() {
    let f = |p: Point3| [2.0 * p[0], p[1], p[2] + 1.0];
    let (param, phys, tets) = kuhn_mesh(f);
    for t in &tets {
        assert!(signed_volume(&param, t) > 0.0);
    }
    assert!(MeccanoVolume::new(&param, &phys, &tets).is_ok());
    // Inverted: a mirror image in the solid.
    let mirrored: Vec<Point3> = phys.iter().map(|p| [-p[0], p[1], p[2]]).collect();
    let e = MeccanoVolume::new(&param, &mirrored, &tets).err().unwrap().to_string();
    assert!(e.contains("inverted"), "{e}");
    // Not a cube.
    let flat: Vec<Point3> = param.iter().map(|p| [p[0], p[1], 0.5 * p[2]]).collect();
    let e = MeccanoVolume::new(&flat, &phys, &tets).err().unwrap().to_string();
    assert!(e.contains("not a cube"), "{e}");
    // A cube the tetrahedra do not fill (as a polycube meccano's bounding cube).
    let e = MeccanoVolume::new(&param, &phys, &tets[..5]).err().unwrap().to_string();
    assert!(e.contains("not one cube") && e.contains("genus"), "{e}");
}

#[test]
fn a_meccano_of_an_affine_box_gives_the_box() {
    // A mesh of the cube refined around one node, mapped onto a box in other units and position.
    let f = |p: Point3| [1000.0 + 40.0 * p[0], -5.0 + 10.0 * p[1] + 2.0 * p[0], 30.0 * p[2]];
    let (param, phys, tets) = kuhn_mesh(f);
    let scale = |p: &Point3| [0.001 * p[0] + 7.0, 0.001 * p[1] - 3.0, 0.001 * p[2]];
    let param: Vec<Point3> = param.iter().map(scale).collect();
    let vol = MeccanoVolume::new(&param, &phys, &tets).unwrap();
    let out = tspline_of_mesh(&vol, &Options::default()).unwrap();
    assert_eq!(out.negative_after, 0);
    assert!(out.node_errors.iter().all(|&e| e < 1e-9 * out.diagonal));
    assert!(out.jacobians.iter().all(|j| j.sj_min > 0.0));
}

#[test]
fn scaled_jacobian_gradient_agrees_with_finite_differences() {
    use super::quality::sj_gradient;
    let mut ts = TSpline::new(adaptive());
    let mut rng = Rng(11);
    // A bent map: the identity's control points moved by up to 2 % of the cube.
    ts.control = (0..ts.anchors.len()).map(|a| ts.greville(a).map(|g| g + 0.02 * (rng.next() - 0.5))).collect();
    let elements = ts.extraction();
    for e in [0, elements.len() / 3, elements.len() - 1] {
        let el = &elements[e];
        let s = [0.3, 0.55, 0.8];
        let (sj, grad) = sj_gradient(el, &ts.control, s);
        // The scaled Jacobian itself matches the Bezier cell's.
        let (_, d) = bezier_cell(el, &ts.control).eval(s);
        assert!((sj - super::jacobian::det_and_scaled(&d).1).abs() < 1e-12);
        for (r, &a) in el.funcs.iter().enumerate().step_by(7) {
            for i in 0..3 {
                let h = 1e-6;
                let mut p = ts.control.clone();
                p[a as usize][i] += h;
                let up = sj_gradient(el, &p, s).0;
                p[a as usize][i] -= 2.0 * h;
                let down = sj_gradient(el, &p, s).0;
                let fd = (up - down) / (2.0 * h);
                assert!((fd - grad[r][i]).abs() < 1e-5 * (1.0 + fd.abs()), "element {e} function {a} axis {i}: {fd} vs {}", grad[r][i]);
            }
        }
    }
}

#[test]
fn bezier_points_move_linearly_with_the_control_points() {
    // The quality optimisation's line search moves a cell's Bezier points by
    // extraction_sum(dP) / w, the weights fixed: check it against a fresh extraction.
    use super::bezier::extraction_sum;
    let mut ts = TSpline::new(adaptive());
    let mut rng = Rng(5);
    ts.control = (0..ts.anchors.len()).map(|a| ts.greville(a)).collect();
    let delta: Vec<Point3> = (0..ts.anchors.len()).map(|a| if a % 3 == 0 { rng.point().map(|v| 0.02 * (v - 0.5)) } else { [0.0; 3] }).collect();
    let moved: Vec<Point3> = ts.control.iter().zip(&delta).map(|(p, d)| [p[0] + d[0], p[1] + d[1], p[2] + d[2]]).collect();
    let elements = ts.extraction();
    let mut changed = 0;
    for el in &elements {
        let (c0, c1) = (bezier_cell(el, &ts.control), bezier_cell(el, &moved));
        let hp = extraction_sum(el, |a| {
            let d = delta[a as usize];
            (d != [0.0; 3]).then_some([d[0], d[1], d[2], 0.0])
        });
        for k in 0..64 {
            assert!((c0.weights[k] - c1.weights[k]).abs() < 1e-14);
            for i in 0..3 {
                let dq = hp[k][i] / c0.weights[k];
                assert!((c0.points[k][i] + dq - c1.points[k][i]).abs() < 1e-14, "{} vs {}", c0.points[k][i] + dq, c1.points[k][i]);
                changed += (dq != 0.0) as usize;
            }
        }
    }
    assert!(changed > 0);
}
