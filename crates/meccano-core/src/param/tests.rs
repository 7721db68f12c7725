//! End-to-end tests of the cube map on real and synthetic surfaces.
//! Run with `--nocapture` to see the distortion figures.

use super::shapes::{read_obj, synthetic};
use super::*;
use crate::geometry::{norm, sub};
use std::ops::ControlFlow;

fn surface(name: &str) -> (Vec<Point3>, Vec<[u32; 3]>) {
    match name {
        "nefertiti" | "fandisk" => read_obj(&format!("{}/../../data/surfaces/{name}.obj", env!("CARGO_MANIFEST_DIR"))).unwrap(),
        _ => synthetic(name, 4),
    }
}

fn diagonal(v: &[Point3]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in v {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    norm(sub(hi, lo))
}

/// Random points on the cube boundary (user coordinates), from a fixed seed.
fn random_cube_points(m: &CubeMap, n: usize, seed: u64) -> Vec<Point3> {
    let mut s = seed;
    let mut u = move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let face = ((u() * 6.0) as u8).min(5);
            let q = cube::from_face(face, [u(), u()]);
            m.to_user(q)
        })
        .collect()
}

/// The checks every surface must pass: bijective, Pi round-trip, random points on the surface.
fn check_surface(name: &str) {
    let (v, f) = surface(name);
    let t = std::time::Instant::now();
    let m = parameterize(&v, &f, &ParamOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
    let secs = t.elapsed().as_secs_f64();
    assert!(m.is_bijective(), "{name}: {:?}", m.checks);
    for c in &m.checks {
        assert_eq!((c.flipped, c.degenerate), (0, 0), "{name} patch {}", c.face);
        assert!(c.boundary_ok && (c.area - 1.0).abs() < 1e-9, "{name} patch {}: {c:?}", c.face);
    }
    let diag = diagonal(&v);
    // Round trip of the input vertices.
    let cube_pts = m.cube_points();
    let (back, _) = m.pi(&cube_pts[..m.n_input]).unwrap();
    let worst = v.iter().zip(&back).map(|(a, b)| norm(sub(*a, *b))).fold(0.0, f64::max);
    assert!(worst <= 1e-9 * diag, "{name}: round trip error {worst:e} (diagonal {diag})");
    // Random cube points land on the input triangle Pi names.
    let q = random_cube_points(&m, 20000, 7);
    let (x, tri) = m.pi(&q).unwrap();
    for (p, &t) in x.iter().zip(&tri) {
        let [a, b, c] = f[t as usize].map(|i| v[i as usize]);
        let n = cross(sub(b, a), sub(c, a));
        let off = dot(sub(*p, a), n).abs() / norm(n);
        assert!(off <= 1e-9 * diag, "{name}: Pi point off its triangle's plane by {off:e}");
        // Inside the triangle: the three sub-triangles agree in orientation with n.
        for (e0, e1) in [(a, b), (b, c), (c, a)] {
            assert!(dot(cross(sub(e1, e0), sub(*p, e0)), n) >= -1e-9 * diag * diag * norm(n));
        }
    }
    let d = m.distortion();
    let all = d.last().unwrap();
    let fr: Vec<f64> = d[..6].iter().map(|x| x.area_fraction).collect();
    println!(
        "{name:10} V={:6} F={:6} splits={:4} rejected={} labelling={} t={secs:.2}s | area ratio q01/q50/q99 {:.2e}/{:.2}/{:.2} | conformal q50/q99/max {:.2}/{:.2}/{:.2e} | patch area min/max {:.3}/{:.3}",
        v.len(), f.len(), m.stats.splits, m.stats.rejected_labellings, m.stats.labelling,
        all.area_ratio.q01, all.area_ratio.q50, all.area_ratio.q99,
        all.conformal.q50, all.conformal.q99, all.conformal.max,
        fr.iter().cloned().fold(1.0, f64::min), fr.iter().cloned().fold(0.0, f64::max)
    );
}

// One test per surface; spot and the hole-filled bunny join once surface intake is merged.
#[test]
fn bijective_on_nefertiti() {
    check_surface("nefertiti");
}
#[test]
fn bijective_on_fandisk() {
    check_surface("fandisk");
}
#[test]
fn bijective_on_ellipsoid_10_1_1() {
    check_surface("ellipsoid");
}
#[test]
fn bijective_on_bumpy_sphere() {
    check_surface("bumpy");
}
#[test]
fn bijective_on_c_tube() {
    check_surface("ctube");
}
#[test]
fn bijective_on_dumbbell() {
    check_surface("dumbbell");
}

#[test]
fn every_labelling_is_bijective_where_it_applies() {
    let (v, f) = synthetic("bumpy", 3);
    for lab in [Labelling::Flow, Labelling::Central, Labelling::TutteSphere] {
        let m = parameterize(&v, &f, &ParamOptions { labellings: vec![lab], ..Default::default() }).unwrap();
        assert!(m.is_bijective() && m.stats.labelling == lab.name());
    }
}

#[test]
fn no_dividing_edge_survives() {
    let (v, f) = synthetic("bumpy", 3);
    let m = parameterize(&v, &f, &ParamOptions::default()).unwrap();
    // Every image triangle has an interior point or spans a corner: none has its three
    // vertices on one side of the square.
    for (t, tri) in m.f.iter().enumerate() {
        let st = tri.map(|i| cube::to_face(m.label[t], m.uvw[i as usize]));
        for k in 0..2 {
            for side in [0.0, 1.0] {
                assert!(!st.iter().all(|p| p[k] == side), "triangle {t} lies on one side of its square");
            }
        }
    }
}

#[test]
fn validation_catches_a_fold() {
    let (v, f) = synthetic("bumpy", 3);
    let m = parameterize(&v, &f, &ParamOptions::default()).unwrap();
    let he = topology::HalfEdges::new(m.v.len(), &m.f).unwrap();
    // Move one interior vertex of a patch across its neighbours.
    let interior = (0..m.v.len())
        .find(|&i| {
            let q = m.uvw[i];
            q.iter().filter(|&&c| c == 0.0 || c == 1.0).count() == 1
        })
        .unwrap();
    let mut uvw = m.uvw.clone();
    let face = (0..6u8).find(|&fc| uvw[interior][cube::axis(fc)] == cube::side(fc) as f64).unwrap();
    let st = cube::to_face(face, uvw[interior]);
    // Far outside its (small) star: the signed angles around it then sum to 0, not 2 pi, so
    // some triangle of the star must turn negative.
    let far = |x: f64| if x < 0.5 { 0.99 } else { 0.01 };
    uvw[interior] = cube::from_face(face, [far(st[0]), far(st[1])]);
    let checks = validate::validate(&m.f, &m.label, &uvw, &he);
    assert!(!checks[face as usize].is_bijective());
    assert!(checks[face as usize].flipped > 0);
    // A vertex pushed off the square breaks the boundary or the orientation test too.
    let mut uvw = m.uvw.clone();
    let b = m.corners[0];
    uvw[b as usize] = [0.5, 0.0, 0.0];
    let checks = validate::validate(&m.f, &m.label, &uvw, &he);
    assert!(checks.iter().any(|c| !c.is_bijective()));
}

#[test]
fn user_cube_and_off_cube_points() {
    let (v, f) = synthetic("bumpy", 3);
    let opts = ParamOptions { cube: CubePlacement { center: Some([1.0, 2.0, 3.0]), edge: Some(4.0) }, ..Default::default() };
    let m = parameterize(&v, &f, &opts).unwrap();
    assert_eq!(m.origin, [-1.0, 0.0, 1.0]);
    let p = m.cube_points();
    assert!(p.iter().all(|q| q.iter().zip(m.origin).all(|(&c, o)| c >= o && c <= o + 4.0)));
    let err = m.pi(&[[-1.0, 0.5, 2.0], [1.0, 2.0, 3.0]]).unwrap_err();
    assert!(matches!(err, MeccanoError::PointOffCube { index: 1, .. }), "{err}");
}

#[test]
fn bad_surfaces_are_refused() {
    let (v, mut f) = synthetic("bumpy", 3);
    f.pop();
    assert!(matches!(parameterize(&v, &f, &ParamOptions::default()), Err(MeccanoError::InvalidInput(m)) if m.contains("not closed")));
}

/// With zig-zag patch boundaries fandisk had 2 folded grid triangles at 16 per side and 25 at
/// 64, nearly all at the cube's edges; exact boundaries leave none. Both in the first valid
/// orientation (the least distorted of six folds one grid triangle at 64, at no cube edge:
/// a fold inside a patch, which the exact cut does not address).
#[test]
fn exact_patch_boundaries_leave_no_folded_mapped_triangle() {
    let folded_grid_triangles = |m: &CubeMap, v: &[Point3], f: &[[u32; 3]], n: usize| distortion::folded_on_grid(m, v, f, n).unwrap().0;
    let (v, f) = surface("fandisk");
    let first = ParamOptions { orientations_solved: 1, ..ParamOptions::default() };
    let m = parameterize(&v, &f, &first).unwrap();
    assert!(m.is_bijective());
    for n in [16, 64] {
        assert_eq!(folded_grid_triangles(&m, &v, &f, n), 0, "grid {n}");
    }
    // The whole-triangle labelling this replaces does fold (so the test can fail).
    let mut zigzag = first.clone();
    zigzag.patches.exact_boundaries = false;
    let z = parameterize(&v, &f, &zigzag).unwrap();
    assert!(folded_grid_triangles(&z, &v, &f, 64) > 0);
}

/// The kept map is the least distorted of the first `orientations_solved` valid orientations,
/// each solved here again on its own; and on nefertiti it beats the first valid one, which the
/// patch-balance order alone would have kept (measured: area-weighted mean conformal
/// distortion 1.62 -> 1.34, mesh mean q1 0.607 -> 0.751 at the default tolerance).
#[test]
fn the_least_distorted_orientation_is_kept() {
    let (v, f) = surface("nefertiti");
    let opts = ParamOptions::default();
    let m = parameterize(&v, &f, &opts).unwrap();
    assert_eq!(m.stats.labelling, "tutte-sphere");
    assert_eq!(m.stats.orientations_solved, opts.orientations_solved);
    let he = topology::check_genus0_surface(&v, &f).unwrap();
    let dirs = sphere::tutte_sphere(&v, &f).unwrap();
    let mut scores = Vec::new();
    patches::for_each_decomposition(&v, &f, &he, &dirs, &opts.patches, &mut |d| {
        let s = solve_patches(&d).unwrap();
        scores.push((mean_conformal_distortion(&d.v, &d.f, &d.label, &s.uvw), d.rotation));
        if scores.len() == opts.orientations_solved {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    let best = scores.iter().min_by(|a, b| a.0.total_cmp(&b.0)).unwrap();
    assert_eq!(m.stats.mean_conformal_distortion, best.0);
    assert_eq!(m.rotation, best.1);
    assert!(best.0 < 0.9 * scores[0].0, "{scores:?}");
    // The score is the map's own distortion: the kept map's overall mean agrees with it.
    let overall = m.distortion()[6].conformal.mean;
    assert!((overall - best.0).abs() < 0.2 * best.0, "{overall} vs {}", best.0);
}

#[test]
fn the_l2_stretch_of_a_similarity_is_its_inverse_scale() {
    // The square triangle (0,0),(1,0),(0,1) onto a surface triangle twice as large, rotated.
    let x = [[0.0, 0.0, 1.0], [0.0, 2.0, 1.0], [-2.0, 0.0, 1.0]];
    let (s2, area) = stretch::l2_stretch_squared(x, [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
    assert!((s2 - 4.0).abs() < 1e-12 && (area - 0.5).abs() < 1e-15, "{s2} {area}");
    // Squeezing the square's triangle 100 times in one direction raises the stretch.
    let (squeezed, _) = stretch::l2_stretch_squared(x, [[0.0, 0.0], [1.0, 0.0], [0.0, 0.01]]);
    assert!(squeezed > 1000.0 * s2);
}

/// The thin neck of the dumbbell is squeezed by the mean value map; the reweighting must
/// unsqueeze it and keep the map exactly one-to-one with a working Pi.
#[test]
fn stretch_reweighting_unsqueezes_a_thin_neck_and_stays_one_to_one() {
    let (v, f) = surface("dumbbell");
    let plain = parameterize(&v, &f, &ParamOptions::default()).unwrap();
    assert!(plain.stats.stretch.is_none());
    let m = parameterize(&v, &f, &ParamOptions { stretch_iterations: 3, ..Default::default() }).unwrap();
    assert!(m.is_bijective(), "{:?}", m.checks);
    let r = m.stats.stretch.clone().unwrap();
    let worst = |s: &[f64; 6]| s.iter().cloned().fold(0.0, f64::max);
    let (q_plain, q_new) = (plain.distortion().last().unwrap().area_ratio.q01, m.distortion().last().unwrap().area_ratio.q01);
    println!("dumbbell: L2 stretch per patch {:?} -> {:?}, kept {:?}; area ratio q01 {q_plain:.2e} -> {q_new:.2e}", r.before, r.after, r.kept);
    for k in 0..6 {
        assert!(r.after[k] <= r.before[k]);
        assert!((patch_stretch_of(&m, k as u8) - r.after[k]).abs() <= 1e-9 * r.after[k]);
    }
    assert!(worst(&r.after) < 0.9 * worst(&r.before), "{:?} -> {:?}", r.before, r.after);
    assert!(q_new > 2.0 * q_plain, "area ratio q01 {q_plain:e} -> {q_new:e}");
    let diag = diagonal(&v);
    let (back, _) = m.pi(&m.cube_points()[..m.n_input]).unwrap();
    let err = v.iter().zip(&back).map(|(a, b)| norm(sub(*a, *b))).fold(0.0, f64::max);
    assert!(err <= 1e-9 * diag, "round trip {err:e}");
}

fn patch_stretch_of(m: &CubeMap, face: u8) -> f64 {
    let d = patches::Decomposition { v: m.v.clone(), f: m.f.clone(), parent: m.parent.clone(), label: m.label.clone(), corners: m.corners, curves: Vec::new(), rotation: m.rotation, splits: 0, rejected: 0 };
    stretch::patch_stretch(&d, &m.uvw, face)
}

/// A later rank's map solved on its own (`candidate`, as the mesher's retries ask for it) is
/// the map that rank gives when all the orientations are solved, bit for bit.
#[test]
fn one_ranked_orientation_solved_alone_is_the_same_map() {
    let (v, f) = surface("fandisk");
    let all = ParamOptions { orientations_solved: 3, ..ParamOptions::default() };
    let first = parameterize(&v, &f, &all).unwrap();
    assert_eq!(first.stats.ranked_candidates.len(), first.stats.orientations_valid);
    assert!(first.stats.orientations_valid >= 2);
    for rank in 0..first.stats.orientations_valid {
        let ranked = parameterize(&v, &f, &ParamOptions { orientation_rank: rank, ..all.clone() }).unwrap();
        let alone = parameterize(&v, &f, &ParamOptions { candidate: Some(first.stats.ranked_candidates[rank]), ..all.clone() }).unwrap();
        assert_eq!(alone.stats.orientations_solved, 1);
        assert_eq!(alone.stats.mean_conformal_distortion.to_bits(), ranked.stats.mean_conformal_distortion.to_bits(), "rank {rank}");
        assert_eq!(alone.rotation, ranked.rotation);
        assert_eq!(alone.f, ranked.f);
        assert!(alone.uvw.iter().zip(&ranked.uvw).all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits)), "rank {rank}");
    }
    // The ranks are different maps (so the test can tell them apart).
    let second = parameterize(&v, &f, &ParamOptions { orientation_rank: 1, ..all.clone() }).unwrap();
    assert_ne!(second.rotation, first.rotation);
}
