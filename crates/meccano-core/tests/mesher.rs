//! The meccano pipeline end to end on analytic star-shaped surfaces (Pi = the ray from the
//! cube centre), and the chord layer on Kuhn meshes.

use meccano_core::bisection::Polycube;
use meccano_core::geometry::predicates::orient3d;
use meccano_core::geometry::tet_mesh::boundary_faces;
use meccano_core::geometry::{norm, sub, Point3};
use meccano_core::mesher::approximation::Tolerance;
use meccano_core::param::boundary_map::StarShapedMap;
use meccano_core::mesher::chords::{all_boundary_counts, chord_layer, Split};
use meccano_core::mesher::pipeline::{mesh_solid, MeshOptions, MeshOutput};
use std::cmp::Ordering;
use std::collections::HashMap;

fn bumpy() -> StarShapedMap {
    StarShapedMap {
        center: [0.3, -0.2, 0.1],
        semi_axes: [1.6, 1.0, 0.7],
        bumps: vec![(0.08, [3.0, 0.0, 2.0]), (0.05, [0.0, 4.0, -1.0])],
        cube_edge: 0.8,
    }
}

fn run(map: &StarShapedMap, eps_rel: f64, min_level: u32) -> MeshOutput {
    let (v, f) = map.triangulate(24);
    let opts = MeshOptions { tolerance: Tolerance::Relative(eps_rel), min_level, ..MeshOptions::default() };
    mesh_solid(map, &v, &f, &opts, &mut |_, _, _| {}).expect("analytic surfaces mesh")
}

/// The checks every output must pass.
fn check_mesh(map: &StarShapedMap, m: &MeshOutput) {
    let p = |v: u32| m.points[v as usize];
    // Valid: every tetrahedron positive by the exact predicate.
    for (i, t) in m.tets.iter().enumerate() {
        assert_eq!(orient3d(p(t[0]), p(t[1]), p(t[2]), p(t[3])), Ordering::Greater, "tet {i} not positive");
    }
    assert_eq!(m.report.quality.inverted, 0);
    // Conforming: each face in one or two tetrahedra, opposite orientations when two.
    let mut faces: HashMap<[u32; 3], Vec<bool>> = HashMap::new();
    for t in &m.tets {
        for f in [[t[1], t[2], t[3]], [t[0], t[3], t[2]], [t[0], t[1], t[3]], [t[0], t[2], t[1]]] {
            let mut s = f;
            s.sort_unstable();
            // Parity of the sort = orientation of the face as seen from this tetrahedron.
            let even = (f[0] == s[0] && f[1] == s[1]) || (f[1] == s[0] && f[2] == s[1]) || (f[2] == s[0] && f[0] == s[1]);
            faces.entry(s).or_default().push(even);
        }
    }
    for (f, o) in &faces {
        assert!(o.len() <= 2, "face {f:?} in {} tetrahedra", o.len());
        if o.len() == 2 {
            assert_ne!(o[0], o[1], "face {f:?} has the same orientation in both tetrahedra");
        }
    }
    // Closed manifold boundary: every boundary edge in exactly two boundary faces, used once
    // in each direction.
    let bf = boundary_faces(&m.tets);
    let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
    for f in &bf {
        for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
            *edges.entry((a, b)).or_default() += 1;
        }
    }
    for (&(a, b), &c) in &edges {
        assert_eq!(c, 1, "directed edge ({a},{b}) used {c} times");
        assert_eq!(edges.get(&(b, a)), Some(&1), "boundary edge ({a},{b}) is open");
    }
    // Euler characteristic 2 (a sphere).
    let nb = m.boundary.iter().filter(|&&b| b).count() as i64;
    assert_eq!(nb - edges.len() as i64 / 2 + bf.len() as i64, 2);
    // Boundary nodes on the surface.
    for (v, &b) in m.boundary.iter().enumerate() {
        if b {
            let x = m.points[v];
            let d = sub(x, map.center);
            let s = map.surface_point(d.map(|c| c / norm(d)));
            assert!(norm(sub(s, x)) < 1e-9, "boundary node {v} is {} off the surface", norm(sub(s, x)));
        }
    }
    // Parametric coordinates: positive images inside the cube.
    let (origin, edge) = ((map.center.map(|c| c - 0.5 * map.cube_edge)), map.cube_edge);
    let q = |v: u32| m.parametric[v as usize];
    for (i, t) in m.tets.iter().enumerate() {
        assert_eq!(orient3d(q(t[0]), q(t[1]), q(t[2]), q(t[3])), Ordering::Greater, "parametric image of tet {i} not positive");
    }
    for (v, x) in m.parametric.iter().enumerate() {
        for k in 0..3 {
            let u = (x[k] - origin[k]) / edge;
            assert!((-1e-12..=1.0 + 1e-12).contains(&u), "node {v} parametric {x:?} outside the cube");
        }
        if m.boundary[v] {
            let u = x.map(|c| c);
            let on = (0..3).any(|k| ((u[k] - origin[k]) / edge).abs() < 1e-12 || ((u[k] - origin[k]) / edge - 1.0).abs() < 1e-12);
            assert!(on, "boundary node {v} not on the cube boundary in parameter space");
        }
    }
    // The chord layer: nothing with four boundary vertices, no interior face with three.
    assert_eq!(all_boundary_counts(m.points.len(), &m.tets), (0, 0));
}

#[test]
fn ellipsoid_and_bumpy_surface_give_valid_meshes() {
    let e = StarShapedMap::ellipsoid([0.0; 3], [2.0, 0.5, 0.5]);
    let m = run(&e, 2e-6, 6);
    check_mesh(&e, &m);
    assert!(m.adapt.faces_at_level_cap == 0 && m.adapt.max_distance <= m.eps);
    let b = bumpy();
    let m = run(&b, 5e-7, 6);
    check_mesh(&b, &m);
    assert!(m.adapt.max_distance <= m.eps);
    // The surface error is small relative to the size.
    assert!(m.hausdorff.0.max(m.hausdorff.1) < 0.05 * m.diagonal, "{:?}", m.hausdorff);
}

#[test]
fn smaller_tolerance_refines_more_and_approximates_better() {
    let b = bumpy();
    let coarse = run(&b, 4e-6, 3);
    let fine = run(&b, 4e-7, 3);
    assert!(fine.forest_leaves > coarse.forest_leaves);
    assert!(fine.adapt.max_distance < coarse.adapt.max_distance);
    assert!(fine.hausdorff.1 < coarse.hausdorff.1, "{:?} vs {:?}", fine.hausdorff, coarse.hausdorff);
}

#[test]
fn same_mesh_with_one_and_two_threads() {
    let b = bumpy();
    let go = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| run(&b, 1e-6, 6))
    };
    let (a, c) = (go(1), go(2));
    assert_eq!(a.tets, c.tets);
    assert_eq!(a.points, c.points);
    assert_eq!(a.parametric, c.parametric);
}

/// The translated Kuhn grid of the notes: n^3 cubes on [0,1]^3, each cut into the 6 Kuhn
/// tetrahedra around its (1,1,1) diagonal (every diagonal points the same way).
fn kuhn(n: usize) -> (Vec<Point3>, Vec<[u32; 4]>) {
    let id = |i: usize, j: usize, k: usize| (i + (n + 1) * (j + (n + 1) * k)) as u32;
    let mut p = Vec::new();
    for k in 0..=n {
        for j in 0..=n {
            for i in 0..=n {
                p.push([i, j, k].map(|c| c as f64 / n as f64));
            }
        }
    }
    let mut t = Vec::new();
    let unit = |a: usize| [(a == 0) as usize, (a == 1) as usize, (a == 2) as usize];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                for perm in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
                    let mut c = [i, j, k];
                    let mut tet = [id(c[0], c[1], c[2]); 4];
                    for (s, &a) in perm.iter().enumerate() {
                        let e = unit(a);
                        c = [c[0] + e[0], c[1] + e[1], c[2] + e[2]];
                        tet[s + 1] = id(c[0], c[1], c[2]);
                    }
                    let [a, b, cc, d] = tet.map(|v| p[v as usize]);
                    if orient3d(a, b, cc, d) == Ordering::Less {
                        tet.swap(2, 3);
                    }
                    t.push(tet);
                }
            }
        }
    }
    (p, t)
}

#[test]
fn chord_layer_on_kuhn_cubes_matches_the_notes() {
    for n in [4usize, 8] {
        let (p, t) = kuhn(n);
        let (four, _) = all_boundary_counts(p.len(), &t);
        assert_eq!(four, 18 * n - 12, "n = {n}");
        let layer = chord_layer(&p, &t);
        let edges = layer.splits.iter().filter(|s| matches!(s, Split::Edge { .. })).count();
        assert_eq!(edges, 12 * (n - 1), "n = {n}");
        assert_eq!(all_boundary_counts(layer.points.len(), &layer.tets), (0, 0));
        // Positive, same volume, every new tetrahedron inside its leaf.
        let vol = |pts: &[Point3], t: &[u32; 4]| {
            let [a, b, c, d] = t.map(|v| pts[v as usize]);
            let (u, v, w) = (sub(b, a), sub(c, a), sub(d, a));
            u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0])
        };
        let mut by_leaf = vec![0.0; t.len()];
        for (i, tt) in layer.tets.iter().enumerate() {
            let v = vol(&layer.points, tt);
            assert!(v > 0.0);
            by_leaf[layer.leaf_of_tet[i] as usize] += v;
        }
        for (i, tt) in t.iter().enumerate() {
            assert!((by_leaf[i] - vol(&p, tt)).abs() < 1e-12, "leaf {i} volume not preserved");
        }
        // Deterministic: the layer of the same leaf mesh is the same.
        assert_eq!(chord_layer(&p, &t), layer);
    }
}

#[test]
fn kossaczky_meshes_keep_no_all_boundary_element_after_the_layer() {
    // Uniform bisection: subcube diagonals radiate from the parent cube's centre, so levels
    // 3k have no chord at all; intermediate levels and graded meshes can have some.
    let mut f = Polycube::new(&[[0, 0, 0]]).unwrap().forest();
    let mut seen = 0;
    for level in 1..=7 {
        f.refine(&f.leaves()).unwrap();
        let l = f.leaf_mesh();
        let before = all_boundary_counts(l.points.len(), &l.tets);
        if level % 3 == 0 {
            assert_eq!(before.0, 0, "level {level}");
        }
        seen += before.0 + before.1;
        let layer = chord_layer(&l.points, &l.tets);
        assert_eq!(all_boundary_counts(layer.points.len(), &layer.tets), (0, 0), "level {level}");
    }
    for _ in 0..8 {
        let near: Vec<u32> = f
            .leaves()
            .into_iter()
            .filter(|&e| f.vertices(e).iter().any(|&v| norm(sub(f.node_coords(v), [1.0, 0.0, 0.3])) < 0.3))
            .collect();
        f.refine(&near).unwrap();
        let l = f.leaf_mesh();
        let before = all_boundary_counts(l.points.len(), &l.tets);
        seen += before.0 + before.1;
        let layer = chord_layer(&l.points, &l.tets);
        assert_eq!(all_boundary_counts(layer.points.len(), &layer.tets), (0, 0));
    }
    // Observed: Kossaczky bisection of the Kuhn cube never makes them (the layer is a guard).
    assert_eq!(seen, 0);
}


#[test]
fn ray_cast_map_reproduces_the_analytic_map_on_its_triangulation_vertices() {
    use meccano_core::param::boundary_map::{BoundaryMap, RayCastMap};
    let e = StarShapedMap::ellipsoid([0.0; 3], [1.5, 1.0, 0.8]);
    let (v, f) = e.triangulate(8);
    let r = RayCastMap::new(&v, &f).unwrap();
    let (o, edge) = r.cube();
    assert!(norm(o.map(|x| x + 0.5 * edge)) < 1e-9, "centroid of a symmetric surface is its centre");
    // Grid vertices of the cube surface map onto the triangulation's vertices.
    let (grid, _) = meccano_core::param::boundary_map::cube_surface_grid(8);
    for (q, x) in grid.iter().zip(&v) {
        assert!(norm(sub(r.map_point(*q).unwrap(), *x)) < 1e-9);
    }
    // A dent through the centroid is refused with a typed error.
    let mut bad = v.clone();
    bad[0] = v[0].map(|x| -0.5 * x);
    assert!(RayCastMap::new(&bad, &f).is_err());
    let m = mesh_solid(&r, &v, &f, &MeshOptions { tolerance: Tolerance::Relative(2e-6), min_level: 6, ..MeshOptions::default() }, &mut |_, _, _| {}).unwrap();
    assert_eq!(m.report.quality.inverted, 0);
}

#[test]
fn cube_parameterization_pi_meshes_a_triangulated_ellipsoid() {
    use meccano_core::param::parameterize;
    let b = bumpy();
    let (v, f) = b.triangulate(12);
    let map = parameterize(&v, &f, &Default::default()).unwrap();
    let m = mesh_solid(&map, &v, &f, &MeshOptions { tolerance: Tolerance::Relative(1e-6), min_level: 6, ..MeshOptions::default() }, &mut |_, _, _| {});
    match m {
        Ok(m) => {
            assert_eq!(m.report.quality.inverted, 0);
            assert_eq!(all_boundary_counts(m.points.len(), &m.tets), (0, 0));
            println!("param Pi: {} tets, min q1 {:.3} mean {:.3}", m.tets.len(), m.report.quality.q1.min, m.report.quality.q1.mean);
        }
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn a_length_tolerance_bounds_the_distance_to_the_surface_both_ways_and_keeps_the_boundary_on_it() {
    use meccano_core::param::boundary_map::BoundaryMap;
    use meccano_core::param::parameterize;
    let (v, f) = bumpy().triangulate(12);
    let map = parameterize(&v, &f, &Default::default()).unwrap();
    let diag = meccano_core::geometry::bbox_diagonal(&v);
    let mut last = usize::MAX;
    for rel in [2e-2, 5e-3] {
        let opts = MeshOptions { tolerance: Tolerance::LengthRelative(rel), min_level: 6, ..MeshOptions::default() };
        let m = mesh_solid(&map, &v, &f, &opts, &mut |_, _, _| {}).unwrap();
        assert_eq!(m.report.quality.inverted, 0);
        // The exact bound, measured on the mesh after SUS, holds; the sampled distance is below it.
        assert!(m.hausdorff_bound <= rel * diag * (1.0 + 1e-12), "bound {} > {}", m.hausdorff_bound, rel * diag);
        assert!(m.hausdorff.0.max(m.hausdorff.1) <= m.hausdorff_bound * (1.0 + 1e-9), "{:?} vs {}", m.hausdorff, m.hausdorff_bound);
        // Every boundary node is Pi of its meccano position (on the surface) to 1e-9 of the diagonal.
        for (i, &b) in m.boundary.iter().enumerate() {
            if b {
                let on = map.map_point(m.unit[i]).unwrap();
                assert!(norm(sub(on, m.points[i])) <= 1e-9 * diag, "node {i} is {} off Pi", norm(sub(on, m.points[i])));
            }
        }
        assert!(m.tets.len() > last || last == usize::MAX);
        last = m.tets.len();
    }
}

/// `refine_fraction`: the refinement meets that fraction of a length tolerance (more elements),
/// the exact bound after SUS still holds at the full tolerance, and a fraction outside (0, 1] is
/// refused before any work.
#[test]
fn a_refinement_to_a_fraction_of_the_length_tolerance_refines_more_and_keeps_the_full_bound() {
    use meccano_core::param::parameterize;
    let (v, f) = bumpy().triangulate(12);
    let map = parameterize(&v, &f, &Default::default()).unwrap();
    let diag = meccano_core::geometry::bbox_diagonal(&v);
    let rel = 1e-2;
    let go = |refine_fraction: f64| mesh_solid(&map, &v, &f, &MeshOptions { tolerance: Tolerance::LengthRelative(rel), min_level: 6, refine_fraction, ..MeshOptions::default() }, &mut |_, _, _| {});
    let (full, half) = (go(1.0).unwrap(), go(0.5).unwrap());
    assert!(full.adapt.max_distance > 0.5 * rel * diag, "the test needs a tolerance the full refinement uses: {}", full.adapt.max_distance / diag);
    assert!(half.adapt.max_distance <= 0.5 * rel * diag, "refined to {} of the diagonal", half.adapt.max_distance / diag);
    assert!(half.tets.len() > full.tets.len(), "{} vs {} tets", half.tets.len(), full.tets.len());
    for m in [&full, &half] {
        assert_eq!(m.report.quality.inverted, 0);
        assert!(m.hausdorff_bound <= rel * diag * (1.0 + 1e-12), "bound {} > {}", m.hausdorff_bound, rel * diag);
    }
    for bad in [0.0, -0.5, 1.5, f64::NAN] {
        match go(bad) {
            Err(meccano_core::MeccanoError::InvalidInput(msg)) => assert!(msg.contains("fraction"), "{msg}"),
            other => panic!("fraction {bad}: expected InvalidInput, got {:?}", other.map(|m| m.tets.len())),
        }
    }
}

#[test]
fn a_refinement_past_its_element_budget_stops_with_the_budget_error() {
    let map = bumpy();
    let (v, f) = map.triangulate(24);
    let opts = MeshOptions { tolerance: Tolerance::Relative(1e-7), min_level: 6, ..MeshOptions::default() };
    let full = mesh_solid(&map, &v, &f, &opts, &mut |_, _, _| {}).expect("analytic surfaces mesh");
    let budget = full.forest_leaves / 3;
    let mut rounds = 0;
    let err = mesh_solid(&map, &v, &f, &MeshOptions { max_leaves: budget, ..opts }, &mut |stage, _, _| rounds += (stage == "refine") as usize);
    match err {
        Err(e) => {
            let &meccano_core::MeccanoError::ElementBudgetExceeded { budget: b, leaves } = &e else { panic!("expected the budget to stop the refinement, got {e}") };
            assert_eq!(b, budget);
            assert!(leaves > budget && leaves < full.forest_leaves, "stopped at {leaves} leaves, budget {budget}, full {}", full.forest_leaves);
            assert!(e.to_string().contains("element budget"), "{e}");
        }
        Ok(m) => panic!("expected the budget to stop the refinement, got a mesh of {} elements", m.tets.len()),
    }
    assert!(rounds > 0);
}

/// The polish (more SUS sweeps after the mesh is valid, the boundary sliding through Pi within
/// the distance bound it had): the mean quality rises, the minimum and the bound do not get
/// worse, the mesh stays valid with every boundary node on Pi of its meccano position and a
/// positive parametric mesh, and one thread or two give the same mesh.
#[test]
fn polish_raises_mean_quality_and_keeps_the_bound_the_boundary_and_the_parameterization() {
    use meccano_core::param::boundary_map::BoundaryMap;
    use meccano_core::param::parameterize;
    let (v, f) = bumpy().triangulate(12);
    let map = parameterize(&v, &f, &Default::default()).unwrap();
    let diag = meccano_core::geometry::bbox_diagonal(&v);
    let go = |polish_sweeps: usize, threads: usize| {
        let opts = MeshOptions { tolerance: Tolerance::Relative(2e-6), min_level: 6, polish_sweeps, ..MeshOptions::default() };
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| mesh_solid(&map, &v, &f, &opts, &mut |_, _, _| {}).unwrap())
    };
    let (plain, polished) = (go(0, 2), go(100, 2));
    assert_eq!(plain.tets.len(), polished.tets.len());
    let q = |m: &MeshOutput| (m.report.quality.q1.min, m.report.quality.q1.mean);
    assert_eq!(polished.report.quality.inverted, 0);
    assert!(q(&polished).1 > q(&plain).1 + 1e-3, "mean q1 {} -> {}", q(&plain).1, q(&polished).1);
    assert!(q(&polished).0 >= q(&plain).0, "min q1 {} -> {}", q(&plain).0, q(&polished).0);
    assert!(polished.hausdorff_bound <= plain.hausdorff_bound * (1.0 + 1e-12), "bound {} -> {}", plain.hausdorff_bound, polished.hausdorff_bound);
    assert!(polished.sus_sweeps > plain.sus_sweeps);
    let p = |v: u32| polished.parametric[v as usize];
    for (i, t) in polished.tets.iter().enumerate() {
        assert_eq!(orient3d(p(t[0]), p(t[1]), p(t[2]), p(t[3])), Ordering::Greater, "parametric image of tet {i} not positive");
    }
    for (i, &b) in polished.boundary.iter().enumerate() {
        if b {
            let on = map.map_point(polished.unit[i]).unwrap();
            assert!(norm(sub(on, polished.points[i])) <= 1e-9 * diag, "node {i} is {} off Pi", norm(sub(on, polished.points[i])));
            // Its parametric coordinate is its meccano position.
            let u = map.unit_to_user(polished.unit[i]);
            assert!(norm(sub(u, polished.parametric[i])) <= 1e-12 * diag, "node {i}: parametric {:?} vs meccano {u:?}", polished.parametric[i]);
        }
    }
    let one = go(100, 1);
    assert_eq!(one.points, polished.points);
    assert_eq!(one.parametric, polished.parametric);
}

/// A fine uniform mesh whose inner nodes start from the coarser mesh untangled first: the
/// harmonic relocation's fold is undone there, so far fewer elements are inverted after the
/// mapping than when the relocation starts from the cube, the mesh is valid and 1 thread = 2.
#[test]
fn a_coarse_start_leaves_fewer_elements_inverted_after_the_mapping() {
    let map = StarShapedMap {
        center: [0.3, -0.2, 0.1],
        semi_axes: [2.4, 0.9, 0.5],
        bumps: vec![(0.15, [3.0, 0.0, 2.0]), (0.1, [0.0, 4.0, -1.0])],
        cube_edge: 0.8,
    };
    let (v, f) = map.triangulate(24);
    let level = 12;
    let mesh = |coarse_start_from: u32, threads: usize| {
        let opts = MeshOptions { tolerance: Tolerance::Relative(1e-4), min_level: level, coarse_start_from, ..MeshOptions::default() };
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| mesh_solid(&map, &v, &f, &opts, &mut |_, _, _| {}))
    };
    let direct = mesh(u32::MAX, 2).expect("meshes from the cube");
    let started = mesh(level, 2).expect("meshes from the coarse start");
    println!("inverted after the mapping: {} from the cube, {} from the coarse start; sweeps {} / {}", direct.inverted_after_mapping, started.inverted_after_mapping, direct.sus_sweeps, started.sus_sweeps);
    assert!(direct.inverted_after_mapping > 0, "the relocation from the cube folds this solid");
    assert!(3 * started.inverted_after_mapping < direct.inverted_after_mapping, "{} vs {}", started.inverted_after_mapping, direct.inverted_after_mapping);
    check_mesh(&map, &started);
    let one = mesh(level, 1).unwrap();
    assert_eq!(one.points, started.points);
    assert_eq!(one.tets, started.tets);
}
