//! Whole-mesh tests of SUS on meshes tangled on purpose.
//!
//! A Kuhn cube mesh whose boundary nodes are mapped onto a curved surface has tetrahedra with
//! four boundary vertices, and tetrahedra whose three boundary vertices do not lie on one cube
//! face; no move of inner nodes can repair those when they come out inverted
//! (notes/untangling-experiments.md, Tables 1-2). The test meshes therefore split every chord
//! edge (both ends on the boundary, not in a cube face) before mapping, which removes both
//! kinds; `assert_solvable` checks it, so the tangled cases below have a valid solution.

use super::chart::RadialCubeChart;
use super::sweep::{untangle_and_smooth, BoundaryMode, StopReason, SusOptions};
use super::Metric;
use crate::error::MeccanoError;
use crate::geometry::quality::{mesh_quality, sigma};
use crate::geometry::Point3;
use proptest::prelude::*;
use std::collections::BTreeSet;

/// n^3 cubes on [-1, 1]^3, 6 Kuhn tetrahedra each, positively oriented.
pub(crate) fn kuhn_cube(n: usize) -> (Vec<Point3>, Vec<[u32; 4]>) {
    let m = n + 1;
    let id = |i: usize, j: usize, k: usize| (i + m * (j + m * k)) as u32;
    let mut pts = Vec::with_capacity(m * m * m);
    for k in 0..m {
        for j in 0..m {
            for i in 0..m {
                pts.push([i, j, k].map(|c| -1.0 + 2.0 * c as f64 / n as f64));
            }
        }
    }
    const PERMS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    let mut tets = Vec::with_capacity(6 * n * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                for p in PERMS {
                    let mut c = [i, j, k];
                    let mut t = [id(c[0], c[1], c[2]); 4];
                    for (s, &axis) in p.iter().enumerate() {
                        c[axis] += 1;
                        t[s + 1] = id(c[0], c[1], c[2]);
                    }
                    if sigma(&t.map(|v| pts[v as usize])) < 0.0 {
                        t.swap(1, 2);
                    }
                    tets.push(t);
                }
            }
        }
    }
    (pts, tets)
}

fn on_cube_boundary(c: Point3) -> bool {
    c.iter().any(|v| (v.abs() - 1.0).abs() < 1e-12)
}

/// Whether cube points a and b lie on one face of [-1, 1]^3.
fn share_face(pts: &[Point3], vs: &[u32]) -> bool {
    (0..3).any(|k| [-1.0, 1.0].iter().any(|&s| vs.iter().all(|&v| (pts[v as usize][k] - s).abs() < 1e-12)))
}

/// Split every chord edge at its midpoint (every tetrahedron around it is halved).
pub(crate) fn split_chords(pts: &mut Vec<Point3>, tets: &mut Vec<[u32; 4]>) -> usize {
    let mut edges = BTreeSet::new();
    for t in tets.iter() {
        for a in 0..4 {
            for b in a + 1..4 {
                edges.insert((t[a].min(t[b]), t[a].max(t[b])));
            }
        }
    }
    let chords: Vec<(u32, u32)> = edges
        .into_iter()
        .filter(|&(a, b)| on_cube_boundary(pts[a as usize]) && on_cube_boundary(pts[b as usize]) && !share_face(pts, &[a, b]))
        .collect();
    for &(a, b) in &chords {
        let (pa, pb) = (pts[a as usize], pts[b as usize]);
        let mid = pts.len() as u32;
        pts.push([0, 1, 2].map(|k| 0.5 * (pa[k] + pb[k])));
        let mut extra = Vec::new();
        for t in tets.iter_mut() {
            if t.contains(&a) && t.contains(&b) {
                let mut t2 = *t;
                t.iter_mut().filter(|v| **v == a).for_each(|v| *v = mid);
                t2.iter_mut().filter(|v| **v == b).for_each(|v| *v = mid);
                extra.push(t2);
            }
        }
        tets.extend(extra);
    }
    chords.len()
}

/// The conditions under which inner-node moves can untangle a mapped cube mesh.
fn assert_solvable(cube: &[Point3], tets: &[[u32; 4]]) {
    for t in tets {
        let bnd: Vec<u32> = t.iter().copied().filter(|&v| on_cube_boundary(cube[v as usize])).collect();
        assert!(bnd.len() < 4, "tetrahedron {t:?} has four boundary vertices");
        if bnd.len() == 3 {
            assert!(share_face(cube, &bnd), "tetrahedron {t:?} has a chord face");
        }
    }
}

/// A splitmix64 stream: reproducible random numbers without a dependency.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The cube mesh (chords split) with its boundary nodes projected onto the ellipsoid with
/// semi-axes `a` along rays from the centre and its inner nodes left in place. Also returns
/// the cube positions (for the chart).
fn tangled_ellipsoid(n: usize, a: [f64; 3]) -> (Vec<Point3>, Vec<[u32; 4]>, Vec<Point3>) {
    let (mut cube, mut tets) = kuhn_cube(n);
    assert_eq!(split_chords(&mut cube, &mut tets), 12 * (n - 1));
    assert_solvable(&cube, &tets);
    let chart = RadialCubeChart::new(&cube, a, 1e-12);
    let pts = cube.iter().map(|&c| if on_cube_boundary(c) { chart.map_cube_point(c) } else { c }).collect();
    (pts, tets, cube)
}

fn inverted(pts: &[Point3], tets: &[[u32; 4]]) -> usize {
    mesh_quality(pts, tets).1.iter().filter(|&&b| b).count()
}

fn min_q1(pts: &[Point3], tets: &[[u32; 4]]) -> f64 {
    mesh_quality(pts, tets).0.iter().map(|q| q.q1).fold(f64::INFINITY, f64::min)
}

#[test]
fn kuhn_builder_and_chord_split_are_valid() {
    let (mut pts, mut tets) = kuhn_cube(4);
    assert_eq!(tets.len(), 6 * 64);
    assert_eq!(inverted(&pts, &tets), 0);
    let vol = |p: &[Point3], t: &[[u32; 4]]| t.iter().map(|t| sigma(&t.map(|v| p[v as usize]))).sum::<f64>();
    let before = vol(&pts, &tets);
    split_chords(&mut pts, &mut tets);
    assert_eq!(inverted(&pts, &tets), 0);
    assert!((vol(&pts, &tets) - before).abs() < 1e-12 * before);
    assert_solvable(&pts, &tets);
}

#[test]
fn ellipsoid_projected_cube_is_untangled() {
    for (n, a) in [(6, [1.6, 1.0, 0.6]), (8, [2.0, 0.5, 0.5])] {
        let (pts, tets, _) = tangled_ellipsoid(n, a);
        let before = inverted(&pts, &tets);
        assert!(before > 0, "the test mesh must start tangled");
        let out = untangle_and_smooth(&pts, &tets, &[], BoundaryMode::Fixed, &SusOptions::default()).unwrap();
        let after = inverted(&out.points, &tets);
        assert_eq!(after, 0, "n={n} a={a:?}: {before} inverted before, {after} after; log {:?}", out.log);
        assert!(out.valid() && out.stop == StopReason::Converged, "{:?}", out.stop);
        // Fixed (boundary) nodes keep their coordinates bit for bit.
        let bnd: BTreeSet<u32> = crate::geometry::tet_mesh::boundary_faces(&tets).into_iter().flatten().collect();
        assert!(bnd.iter().all(|&v| out.points[v as usize] == pts[v as usize]));
    }
}

#[test]
fn condition_number_objective_untangles_too() {
    let (pts, tets, _) = tangled_ellipsoid(6, [1.6, 1.0, 0.6]);
    let opts = SusOptions { metric: Metric::ConditionNumber, ..Default::default() };
    let out = untangle_and_smooth(&pts, &tets, &[], BoundaryMode::Fixed, &opts).unwrap();
    assert_eq!(inverted(&out.points, &tets), 0, "{:?}", out.log);
}

fn perturbed_cube(n: usize, amplitude: f64, seed: u64) -> (Vec<Point3>, Vec<[u32; 4]>) {
    let (mut pts, tets) = kuhn_cube(n);
    let h = 2.0 / n as f64;
    let mut rng = Rng(seed);
    for p in pts.iter_mut().filter(|p| !on_cube_boundary(**p)) {
        for c in p.iter_mut() {
            *c += amplitude * h * (2.0 * rng.uniform() - 1.0);
        }
    }
    (pts, tets)
}

#[test]
fn randomly_scrambled_mesh_is_untangled() {
    // Inner nodes moved by up to 0.9 h per coordinate: about a sixth of the elements inverted.
    let (pts, tets) = perturbed_cube(7, 0.9, 7);
    let before = inverted(&pts, &tets);
    assert!(before > tets.len() / 8, "{before} of {}", tets.len());
    let out = untangle_and_smooth(&pts, &tets, &[], BoundaryMode::Fixed, &SusOptions::default()).unwrap();
    assert_eq!(inverted(&out.points, &tets), 0, "{:?}", out.log);
    assert!(out.log.last().unwrap().mean_q1 > 0.6, "{:?}", out.log.last());
}

#[test]
fn result_does_not_depend_on_thread_count() {
    let axes = [1.6, 1.0, 0.6];
    let (pts, tets, cube) = tangled_ellipsoid(6, axes);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| untangle_and_smooth(&pts, &tets, &[], BoundaryMode::Fixed, &SusOptions::default()).unwrap())
    };
    let (a, b) = (run(1), run(2));
    let bits = |p: &[Point3]| p.iter().flat_map(|x| x.map(f64::to_bits)).collect::<Vec<u64>>();
    assert_eq!(bits(&a.points), bits(&b.points));
    assert_eq!(a.log.len(), b.log.len());
    // The same with sliding boundary nodes.
    let chart = RadialCubeChart::new(&cube, axes, 1e-12);
    let slide = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let opts = SusOptions { max_sweeps: 4, ..Default::default() };
        pool.install(|| untangle_and_smooth(&a.points, &tets, &[], BoundaryMode::Sliding(&chart), &opts).unwrap())
    };
    let (c, d) = (slide(1), slide(2));
    assert_ne!(bits(&c.points), bits(&a.points));
    assert_eq!(bits(&c.points), bits(&d.points));
}

#[test]
fn sliding_boundary_stays_on_the_surface_and_improves_quality() {
    let a = [1.6, 1.0, 0.6];
    let (pts, tets, cube) = tangled_ellipsoid(6, a);
    let chart = RadialCubeChart::new(&cube, a, 1e-12);
    let fixed = untangle_and_smooth(&pts, &tets, &[], BoundaryMode::Fixed, &SusOptions::default()).unwrap();
    assert!(fixed.valid());
    let opts = SusOptions { max_sweeps: 10, ..Default::default() };
    let slid = untangle_and_smooth(&fixed.points, &tets, &[], BoundaryMode::Sliding(&chart), &opts).unwrap();
    assert_eq!(inverted(&slid.points, &tets), 0);
    let (f, s) = (fixed.log.last().unwrap(), slid.log.last().unwrap());
    assert!(s.min_q1 >= f.min_q1, "min q1 {} -> {}", f.min_q1, s.min_q1);
    assert!(s.mean_q1 > f.mean_q1 + 1e-3, "mean q1 {} -> {}", f.mean_q1, s.mean_q1);
    let mut moved = 0;
    for &(v, u) in &slid.parameters {
        let x = slid.points[v as usize];
        assert!(chart.on_surface(x, 1e-12), "node {v} left the surface: {x:?}");
        assert!(u[0].abs() <= 1.0 && u[1].abs() <= 1.0);
        // The parameter says where the node is.
        let y = super::chart::BoundaryChart::point(&chart, v, u).unwrap();
        assert!((0..3).all(|k| (x[k] - y[k]).abs() < 1e-15));
        moved += (x != fixed.points[v as usize]) as usize;
    }
    assert!(moved > slid.parameters.len() / 2, "{moved} of {} sliding nodes moved", slid.parameters.len());
    // Nodes the chart keeps fixed (cube edges and corners) do not move.
    for (v, c) in cube.iter().enumerate() {
        if on_cube_boundary(*c) && chart.face(v as u32).is_none() {
            assert_eq!(slid.points[v], fixed.points[v]);
        }
    }
}

#[test]
fn sliding_mode_from_a_tangled_start_untangles_first() {
    // Boundary nodes wait while delta > 0 and slide once the mesh is valid.
    let a = [1.6, 1.0, 0.6];
    let (pts, tets, cube) = tangled_ellipsoid(6, a);
    let chart = RadialCubeChart::new(&cube, a, 1e-12);
    let out = untangle_and_smooth(&pts, &tets, &[], BoundaryMode::Sliding(&chart), &SusOptions::default()).unwrap();
    assert_eq!(inverted(&out.points, &tets), 0, "{:?}", out.log);
    let first_valid = out.log.iter().position(|r| r.inverted == 0).unwrap();
    assert!(first_valid > 0);
    assert!(out.parameters.iter().all(|&(v, _)| chart.on_surface(out.points[v as usize], 1e-12)));
    assert!(out.parameters.iter().any(|&(v, _)| out.points[v as usize] != pts[v as usize]));
}

#[test]
fn unrepairable_elements_end_in_a_reported_stall() {
    // Without the chord split, the 4:1:1 ellipsoid leaves inverted elements whose four vertices
    // are all on the (fixed) boundary: SUS must stop on the stall rule and say it failed.
    let (cube, tets) = kuhn_cube(8);
    let chart = RadialCubeChart::new(&cube, [2.0, 0.5, 0.5], 1e-12);
    let pts: Vec<Point3> = cube.iter().map(|&c| if on_cube_boundary(c) { chart.map_cube_point(c) } else { c }).collect();
    let stuck = tets
        .iter()
        .filter(|t| t.iter().all(|&v| on_cube_boundary(cube[v as usize])) && sigma(&t.map(|v| pts[v as usize])) <= 0.0)
        .count();
    assert!(stuck > 0);
    let opts = SusOptions { stall_sweeps: 5, ..Default::default() };
    let out = untangle_and_smooth(&pts, &tets, &[], BoundaryMode::Fixed, &opts).unwrap();
    assert_eq!(out.stop, StopReason::Stalled);
    assert!(!out.valid());
    assert_eq!(inverted(&out.points, &tets), stuck, "only the unrepairable elements stay inverted");
    // The outcome's flags are the exact ones of the final mesh.
    assert_eq!(out.inverted, mesh_quality(&out.points, &tets).1);
}

#[test]
fn typed_errors_on_bad_input() {
    let (pts, tets) = kuhn_cube(2);
    let o = SusOptions::default();
    let e = untangle_and_smooth(&pts, &tets, &[false; 3], BoundaryMode::Fixed, &o).unwrap_err();
    assert!(matches!(e, MeccanoError::BadShape { what: "fixed", .. }), "{e}");
    let flipped: Vec<[u32; 4]> = tets.iter().map(|t| [t[0], t[2], t[1], t[3]]).collect();
    let e = untangle_and_smooth(&pts, &flipped, &[], BoundaryMode::Fixed, &o).unwrap_err();
    assert!(e.to_string().contains("negatively oriented"), "{e}");
    let e = untangle_and_smooth(&pts, &[[0, 1, 2, 40]], &[], BoundaryMode::Fixed, &o).unwrap_err();
    assert!(matches!(e, MeccanoError::IndexOutOfRange { element: 0, vertex: 40, .. }), "{e}");
    let mut bad = pts.clone();
    bad[3][1] = f64::NAN;
    let e = untangle_and_smooth(&bad, &tets, &[], BoundaryMode::Fixed, &o).unwrap_err();
    assert!(matches!(e, MeccanoError::NonFiniteCoordinate { vertex: 3, .. }), "{e}");
    // A chart that disagrees with the mesh is refused, naming the node.
    let chart = RadialCubeChart::new(&pts, [2.0, 1.0, 1.0], 1e-12);
    let e = untangle_and_smooth(&pts, &tets, &[], BoundaryMode::Sliding(&chart), &o).unwrap_err();
    assert!(e.to_string().contains("boundary chart puts node"), "{e}");
    // Everything fixed: nothing to do, input returned unchanged.
    let out = untangle_and_smooth(&pts, &tets, &vec![true; pts.len()], BoundaryMode::Fixed, &o).unwrap();
    assert_eq!(out.stop, StopReason::NothingToMove);
    assert_eq!(out.points, pts);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]
    /// Smoothing mode: a valid mesh never becomes invalid and its minimum quality never drops,
    /// sweep by sweep; the mean quality goes up.
    #[test]
    fn smoothing_keeps_valid_meshes_valid(seed in any::<u64>(), amplitude in 0.05f64..0.3, n in 3usize..6) {
        let (pts, tets) = perturbed_cube(n, amplitude, seed);
        prop_assume!(inverted(&pts, &tets) == 0);
        let q0 = min_q1(&pts, &tets);
        let opts = SusOptions { max_sweeps: 4, tolerance: 0.0, ..Default::default() };
        let out = untangle_and_smooth(&pts, &tets, &[], BoundaryMode::Fixed, &opts).unwrap();
        let mut prev = q0;
        for r in &out.log {
            prop_assert_eq!(r.inverted, 0);
            prop_assert_eq!(r.delta, 0.0);
            prop_assert!(r.min_q1 >= prev, "min q1 dropped {} -> {}", prev, r.min_q1);
            prev = r.min_q1;
        }
        prop_assert_eq!(inverted(&out.points, &tets), 0);
        prop_assert!(min_q1(&out.points, &tets) >= q0);
        prop_assert!(out.log.last().unwrap().mean_q1 > out.log[0].mean_q1);
    }
}
