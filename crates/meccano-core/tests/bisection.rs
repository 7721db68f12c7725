//! Properties of the Kossaczky bisection engine on random polycubes (tori included) under
//! random sequences of local refinement and coarsening.

use meccano_core::bisection::{
    check_macro, macro_check::check_labelling, BisectionError, Forest, LeafMesh, MacroMesh, Polycube, NONE,
};
use meccano_core::geometry::predicates::orient3d;
use meccano_core::geometry::quality::tet_quality;
use proptest::prelude::*;
use std::cmp::Ordering;
use std::collections::{HashMap, HashSet};

// ---- invariants -------------------------------------------------------------------------

/// Conformity, orientation, neighbour symmetry, no hanging node, boundary on the polycube.
fn check_mesh(pc: &Polycube, f: &Forest) -> LeafMesh {
    let m = f.leaf_mesh();
    assert_eq!(m.tets.len(), f.n_leaves());
    assert_eq!(m.points.len(), f.n_nodes());
    for t in &m.tets {
        let p = t.map(|v| m.points[v as usize]);
        assert_eq!(orient3d(p[0], p[1], p[2], p[3]), Ordering::Greater, "leaf not positively oriented");
    }
    // Every face in one or two leaves; the single ones on the polycube's boundary.
    let mut faces: HashMap<[u32; 3], u32> = HashMap::new();
    for t in &m.tets {
        for i in 0..4 {
            let mut k = [t[(i + 1) % 4], t[(i + 2) % 4], t[(i + 3) % 4]];
            k.sort_unstable();
            *faces.entry(k).or_insert(0) += 1;
        }
    }
    let cubes: HashSet<[i32; 3]> = pc.cubes().iter().copied().collect();
    for (k, &c) in &faces {
        assert!(c <= 2, "face in {c} leaves");
        if c == 1 {
            let p = k.map(|v| m.points[v as usize]);
            let axis = (0..3).find(|&a| p[0][a] == p[1][a] && p[0][a] == p[2][a]);
            let axis = axis.expect("a face in one leaf must lie on the (axis-aligned) boundary");
            let plane = p[0][axis];
            assert_eq!(plane.fract(), 0.0, "single face off the cube grid");
            let centre: Vec<f64> = (0..3).map(|a| (p[0][a] + p[1][a] + p[2][a]) / 3.0).collect();
            let mut lo = [0i32; 3];
            for a in 0..3 {
                lo[a] = centre[a].floor() as i32;
            }
            let (mut below, mut above) = (lo, lo);
            below[axis] = plane as i32 - 1;
            above[axis] = plane as i32;
            assert!(cubes.contains(&below) != cubes.contains(&above), "single face inside the polycube");
        }
    }
    // No node in the middle of a leaf edge (bisection nodes appear at midpoints first).
    let nodes: HashSet<[u64; 3]> = m.points.iter().map(|p| p.map(f64::to_bits)).collect();
    for t in &m.tets {
        for i in 0..4 {
            for j in i + 1..4 {
                let (a, b) = (m.points[t[i] as usize], m.points[t[j] as usize]);
                let mid = [0, 1, 2].map(|k| (0.5 * (a[k] + b[k])).to_bits());
                assert!(!nodes.contains(&mid), "hanging node");
            }
        }
    }
    // Neighbour lists: symmetric, sharing the face.
    for &e in &m.leaf_ids {
        let v = f.vertices(e);
        for (i, &n) in f.neighbours(e).iter().enumerate() {
            if n == NONE {
                continue;
            }
            assert!(f.is_leaf(n));
            assert!(f.neighbours(n).contains(&e));
            let nv = f.vertices(n);
            for k in 0..4 {
                if k != i {
                    assert!(nv.contains(&v[k]), "neighbour does not share the face");
                }
            }
        }
    }
    m
}

/// 6 * total volume * 2^(3 d), exact in integers (coordinates are dyadic).
fn exact_six_volume(m: &LeafMesh, d: u32) -> i128 {
    let s = (1u64 << d) as f64;
    let q: Vec<[i128; 3]> = m.points.iter().map(|p| p.map(|x| {
        let y = x * s;
        assert_eq!(y.fract(), 0.0, "coordinate not dyadic with denominator 2^{d}");
        y as i128
    })).collect();
    m.tets.iter().map(|t| {
        let [a, b, c, e] = t.map(|v| q[v as usize]);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let w = [e[0] - a[0], e[1] - a[1], e[2] - a[2]];
        u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0])
    }).sum()
}

fn assert_volume(pc: &Polycube, m: &LeafMesh) {
    let d = 40;
    assert_eq!(exact_six_volume(m, d), 6 * pc.cubes().len() as i128 * (1i128 << (3 * d)));
}

/// Shape up to similarity: sorted squared edge lengths divided by the largest (exact for the
/// power-of-two scalings of bisection).
fn shape_signature(p: &[[f64; 3]; 4]) -> [u64; 6] {
    let mut l = [0.0f64; 6];
    let mut k = 0;
    for i in 0..4 {
        for j in i + 1..4 {
            l[k] = (0..3).map(|a| (p[i][a] - p[j][a]).powi(2)).sum();
            k += 1;
        }
    }
    l.sort_by(|a, b| a.partial_cmp(b).unwrap());
    l.map(|x| (x / l[5]).to_bits())
}

fn min_q1(m: &LeafMesh) -> f64 {
    m.tets.iter().map(|t| tet_quality(&t.map(|v| m.points[v as usize])).0.q1).fold(f64::INFINITY, f64::min)
}

/// Minimum q1 over the first three uniform bisections of a Kuhn cube (generations 0..3).
fn reference_min_q1() -> f64 {
    let pc = Polycube::new(&[[0, 0, 0]]).unwrap();
    let mut f = pc.forest();
    let mut q = min_q1(&f.leaf_mesh());
    for _ in 0..3 {
        let leaves = f.leaves();
        f.refine(&leaves).unwrap();
        q = q.min(min_q1(&f.leaf_mesh()));
    }
    q
}

// ---- random inputs ------------------------------------------------------------------------

/// A random face-connected set of cubes grown from the origin (may be non-manifold: callers
/// skip those).
fn grow_polycube(steps: &[(usize, usize)]) -> Vec<[i32; 3]> {
    let mut cubes = vec![[0, 0, 0]];
    for &(pick, dir) in steps {
        let mut c = cubes[pick % cubes.len()];
        c[dir % 3] += if dir >= 3 { 1 } else { -1 };
        if !cubes.contains(&c) {
            cubes.push(c);
        }
    }
    cubes
}

/// A ring of 8 cubes around a hole: a solid torus.
fn torus() -> Vec<[i32; 3]> {
    vec![[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0], [2, 2, 0], [1, 2, 0], [0, 2, 0], [0, 1, 0]]
}

#[derive(Debug, Clone)]
enum Op {
    /// Refine the leaves whose centroid is within `radius` of the centroid of leaf
    /// `pick % #leaves`, `times` times.
    Refine { pick: usize, radius: f64, times: u32 },
    /// Coarsen a pseudo-random subset of the leaves (every `stride`-th), `levels` sweeps.
    Coarsen { offset: usize, stride: usize, levels: u32 },
}

fn op_strategy() -> impl Strategy<Value = Op> {
    prop_oneof![
        3 => (0usize..1_000_000, 0.0..0.6f64, 1u32..4).prop_map(|(pick, radius, times)| Op::Refine { pick, radius, times }),
        2 => (0usize..5, 1usize..4, 1u32..3).prop_map(|(offset, stride, levels)| Op::Coarsen { offset, stride, levels }),
    ]
}

fn apply(f: &mut Forest, op: &Op) {
    match op {
        Op::Refine { pick, radius, times } => {
            if f.n_leaves() > 12_000 {
                return;
            }
            let centroid = |e: u32| -> [f64; 3] {
                let v = f.vertices(e).map(|n| f.node_coords(n));
                [0, 1, 2].map(|a| v.iter().map(|p| p[a]).sum::<f64>() / 4.0)
            };
            let leaves = f.leaves();
            let centre = centroid(leaves[pick % leaves.len()]);
            let marked: Vec<u32> = leaves
                .into_iter()
                .filter(|&e| {
                    let c = centroid(e);
                    (0..3).map(|a| (c[a] - centre[a]).powi(2)).sum::<f64>() <= radius * radius
                })
                .collect();
            assert!(!marked.is_empty());
            let new = f.refine_times(&marked, *times, &mut ()).unwrap();
            assert!(new.iter().all(|&e| f.is_leaf(e)));
            assert!(marked.iter().all(|&e| !f.is_leaf(e)), "a marked leaf was not bisected");
        }
        Op::Coarsen { offset, stride, levels } => {
            let marked: Vec<u32> = f.leaves().into_iter().skip(*offset).step_by(*stride).collect();
            let before = f.n_leaves();
            let r = f.coarsen(&marked, *levels).unwrap();
            assert_eq!(f.n_leaves(), before - r.removed_leaves);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Conforming, positive, volume-exact, shape- and quality-bounded after every operation.
    #[test]
    fn random_refine_coarsen_sequences(
        steps in proptest::collection::vec((0usize..16, 0usize..6), 0..7),
        use_torus in proptest::bool::weighted(0.25),
        ops in proptest::collection::vec(op_strategy(), 1..14),
    ) {
        let cubes = if use_torus { torus() } else { grow_polycube(&steps) };
        let pc = match Polycube::new(&cubes) {
            Ok(pc) => pc,
            Err(_) => return Ok(()), // non-manifold growth: not a meccano
        };
        let reference = reference_min_q1();
        let mut f = pc.forest();
        let mut shapes = HashSet::new();
        for op in &ops {
            apply(&mut f, op);
            let m = check_mesh(&pc, &f);
            assert_volume(&pc, &m);
            for t in &m.tets {
                shapes.insert(shape_signature(&t.map(|v| m.points[v as usize])));
            }
            prop_assert!(min_q1(&m) >= reference - 1e-12, "q1 {} below the first-three-bisections minimum {}", min_q1(&m), reference);
        }
        prop_assert!(shapes.len() <= 3, "{} shapes up to similarity", shapes.len());
    }

    /// Refining marked leaves, then coarsening exactly what was created, gives back the mesh.
    #[test]
    fn refine_then_coarsen_is_identity(
        steps in proptest::collection::vec((0usize..16, 0usize..6), 0..6),
        pre in proptest::collection::vec(op_strategy(), 0..4),
        marks in proptest::collection::vec(0usize..10_000, 1..12),
        times in 1u32..4,
    ) {
        let pc = match Polycube::new(&grow_polycube(&steps)) { Ok(pc) => pc, Err(_) => return Ok(()) };
        let mut f = pc.forest();
        f.set_node_data(1, &vec![1.0; f.n_nodes()]).unwrap();
        for op in &pre { apply(&mut f, op); }
        let before = f.leaf_mesh();
        let before_data = f.node_data();
        let slots = (f.n_element_slots(), f.n_node_slots());
        let original: HashSet<u32> = before.leaf_ids.iter().copied().collect();
        let leaves = f.leaves();
        let marked: Vec<u32> = marks.iter().map(|&k| leaves[k % leaves.len()]).collect();
        f.refine_times(&marked, times, &mut ()).unwrap();
        prop_assert!(f.n_leaves() > before.tets.len());
        for _ in 0..1000 {
            let new: Vec<u32> = f.leaves().into_iter().filter(|e| !original.contains(e)).collect();
            if new.is_empty() { break; }
            let r = f.coarsen(&new, 1).unwrap();
            prop_assert!(r.removed_leaves > 0, "coarsening stalled with {} new leaves", new.len());
        }
        prop_assert_eq!(&f.leaf_mesh(), &before);
        prop_assert_eq!(f.node_data(), before_data);
        prop_assert_eq!((f.n_element_slots(), f.n_node_slots()), slots);
    }
}

#[test]
fn determinism_across_thread_counts() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let pc = Polycube::new(&torus()).unwrap();
            let mut f = pc.forest();
            let ops = [
                Op::Refine { pick: 3, radius: 0.5, times: 2 },
                Op::Refine { pick: 100, radius: 0.3, times: 3 },
                Op::Refine { pick: 1000, radius: 0.2, times: 3 },
                Op::Coarsen { offset: 1, stride: 2, levels: 2 },
                Op::Refine { pick: 17, radius: 0.3, times: 1 },
                Op::Refine { pick: 5000, radius: 0.2, times: 2 },
                Op::Coarsen { offset: 0, stride: 3, levels: 1 },
            ];
            for _ in 0..3 {
                for op in &ops {
                    apply(&mut f, op);
                }
            }
            (f.leaf_mesh(), f.boundary_faces())
        })
    };
    let (m1, b1) = run(1);
    let (m2, b2) = run(2);
    assert!(m1.tets.len() > 1000, "{} leaves", m1.tets.len());
    assert_eq!(m1, m2);
    assert_eq!(b1, b2);
}

#[test]
fn uniform_refinement_recovers_kuhn_shapes_every_three_bisections() {
    let pc = Polycube::new(&[[0, 0, 0], [1, 0, 0]]).unwrap();
    let mut f = pc.forest();
    let sig = |m: &LeafMesh| -> HashSet<[u64; 6]> {
        m.tets.iter().map(|t| shape_signature(&t.map(|v| m.points[v as usize]))).collect()
    };
    let level0 = sig(&f.leaf_mesh());
    assert_eq!(level0.len(), 1);
    let mut all = level0.clone();
    for g in 1..=6 {
        let leaves = f.leaves();
        let new = f.refine(&leaves).unwrap();
        assert_eq!(new.len(), 2 * leaves.len(), "uniform bisection must need no closure");
        let m = check_mesh(&pc, &f);
        assert_volume(&pc, &m);
        let s = sig(&m);
        assert_eq!(s.len(), 1, "generation {g} has one shape");
        if g % 3 == 0 {
            assert_eq!(s, level0);
        }
        all.extend(s);
    }
    assert_eq!(all.len(), 3);
    assert_eq!(f.n_leaves(), 12 * 64);
}

#[test]
fn node_data_is_interpolated_and_restricted() {
    let pc = Polycube::new(&torus()).unwrap();
    let mut f = pc.forest();
    let lin = |p: [f64; 3]| [p[0] - 2.0 * p[1] + 0.5 * p[2], 3.0 * p[2]];
    let data: Vec<f64> = f.leaf_mesh().points.iter().flat_map(|&p| lin(p)).collect();
    f.set_node_data(2, &data).unwrap();
    let leaves = f.leaves();
    f.refine_times(&leaves[..5], 4, &mut ()).unwrap();
    let check = |f: &Forest| {
        let m = f.leaf_mesh();
        let d = f.node_data();
        for (i, &p) in m.points.iter().enumerate() {
            assert_eq!(&d[2 * i..2 * i + 2], &lin(p), "P1 data must be reproduced exactly");
        }
    };
    check(&f);
    let all = f.leaves();
    f.coarsen(&all, 2).unwrap();
    check(&f);
    assert!(matches!(f.set_node_data(2, &[1.0]), Err(BisectionError::NodeDataShape { .. })));
}

#[test]
fn boundary_faces_know_their_cube_face() {
    let pc = Polycube::new(&torus()).unwrap();
    let mut f = pc.forest();
    let leaves = f.leaves();
    f.refine_times(&leaves[..20], 5, &mut ()).unwrap();
    let cubes: HashSet<[i32; 3]> = pc.cubes().iter().copied().collect();
    let faces = f.boundary_faces();
    let mut area2 = 0.0; // twice the area
    for bf in &faces {
        let (cube, dir) = pc.cube_face(&f, bf);
        let axis = (dir / 2) as usize;
        let sign = if dir % 2 == 1 { 1.0 } else { -1.0 };
        let mut other = pc.cubes()[cube];
        other[axis] += sign as i32;
        assert!(!cubes.contains(&other), "boundary face against a present cube");
        let p = bf.nodes.map(|n| f.node_coords(n));
        let u = [0, 1, 2].map(|k| p[1][k] - p[0][k]);
        let v = [0, 1, 2].map(|k| p[2][k] - p[0][k]);
        let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
        assert!(n[axis] * sign > 0.0, "face not outward");
        area2 += n[axis].abs();
        assert!(f.is_leaf(bf.leaf));
        let t = f.oriented_vertices(bf.leaf);
        assert!(!bf.nodes.contains(&t[bf.local_face as usize]));
    }
    // 8 cubes in a ring: 8 top + 8 bottom + 8 outer... faces: 32 unit squares.
    assert_eq!(area2, 2.0 * 32.0);
}

#[test]
fn polycube_macro_labelling_is_compatible() {
    for cubes in [vec![[0, 0, 0]], torus(), vec![[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1]]] {
        let m = Polycube::new(&cubes).unwrap().macro_mesh();
        check_labelling(&m, 6).unwrap();
        check_macro(&m.points, &m.tets, &m.types, 3).unwrap();
    }
}

fn grid(n: i32) -> MacroMesh {
    let mut cubes = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                cubes.push([i, j, k]);
            }
        }
    }
    Polycube::new(&cubes).unwrap().macro_mesh()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Whatever labelling the check accepts, local refinement terminates and conforms.
    #[test]
    fn accepted_labellings_refine_conformingly(
        swaps in proptest::collection::vec((0usize..12, 0usize..4, 0usize..4), 0..3),
        types in proptest::collection::vec((0usize..12, 0u8..3), 0..3),
        marks in proptest::collection::vec(0usize..100_000, 6..30),
    ) {
        let pc = Polycube::new(&[[0, 0, 0], [1, 0, 0]]).unwrap();
        let m = pc.macro_mesh();
        let mut tets = m.tets.clone();
        let mut ty = m.types.clone();
        for &(e, i, j) in &swaps { tets[e].swap(i, j); }
        for &(e, t) in &types { ty[e] = t; }
        let Ok(checked) = check_macro(&m.points, &tets, &ty, 6) else { return Ok(()) };
        let mut f = Forest::new(&checked);
        for chunk in marks.chunks(3) {
            let leaves = f.leaves();
            let marked: Vec<u32> = chunk.iter().map(|&k| leaves[k % leaves.len()]).collect();
            f.refine(&marked).unwrap();
        }
        let mesh = check_mesh(&pc, &f);
        assert_volume(&pc, &mesh);
    }
}

fn unit_cube() -> MacroMesh {
    Polycube::new(&[[0, 0, 0]]).unwrap().macro_mesh()
}

#[test]
fn bad_labellings_are_rejected() {
    let m = grid(2);
    let ones = vec![1u8; m.tets.len()];
    assert!(matches!(check_macro(&m.points, &m.tets, &ones, 6), Err(BisectionError::IncompatibleLabels { .. })));
    // Random vertex orders (fixed seed): the note's experiment found every such run to fail.
    let mut state = 12345u64;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 33) as usize
    };
    let m2 = Polycube::new(&[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]).unwrap().macro_mesh();
    let mut tets = m2.tets.clone();
    for t in tets.iter_mut() {
        for i in (1..4).rev() {
            t.swap(i, next() % (i + 1));
        }
    }
    assert!(matches!(check_macro(&m2.points, &tets, &m2.types, 6), Err(BisectionError::IncompatibleLabels { .. })));
}

#[test]
fn bad_macro_structure_is_rejected() {
    let m = unit_cube();
    let (p, t, ty) = (&m.points, &m.tets, &m.types);
    let mut bad = t.clone();
    bad[2][1] = 99;
    assert!(matches!(check_macro(p, &bad, ty, 1), Err(BisectionError::MacroInput(_))));
    assert!(matches!(check_macro(p, t, &ty[1..], 1), Err(BisectionError::MacroInput(_))));
    let mut bad = ty.clone();
    bad[0] = 3;
    assert!(matches!(check_macro(p, t, &bad, 1), Err(BisectionError::BadElementType { element: 0, ty: 3 })));
    let mut bad = t.clone();
    bad[1][2] = bad[1][0];
    assert!(matches!(check_macro(p, &bad, ty, 1), Err(BisectionError::RepeatedVertex { element: 1, .. })));
    let mut flat = p.clone();
    flat[1] = [0.5, 0.5, 0.0]; // element 0 = nodes (0, 5, 4, 1) now lies in the plane x = y
    assert!(matches!(check_macro(&flat, t, ty, 1), Err(BisectionError::DegenerateElement { element: 0 })));
    let mut extra = p.clone();
    extra.push([9.0, 9.0, 9.0]);
    assert!(matches!(check_macro(&extra, t, ty, 1), Err(BisectionError::UnusedNode { node: 8 })));
    // The same element twice: its faces are shared by overlapping copies.
    let mut dup = t.clone();
    dup.push(t[0]);
    let mut dty = ty.clone();
    dty.push(0);
    assert!(check_macro(p, &dup, &dty, 1).is_err());
    // Three elements on one face.
    let pts3 = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.2, 0.2, 2.0]];
    let tets3 = vec![[0, 1, 2, 3], [0, 1, 2, 4], [0, 1, 2, 5]];
    assert!(matches!(check_macro(&pts3, &tets3, &[0, 0, 0], 1), Err(BisectionError::NonManifoldFace { count: 3, .. })));
    // Two tetrahedra touching only along an edge.
    let pts4 = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, -1.0, 0.0], [1.0, 0.0, -1.0]];
    let tets4 = vec![[0, 1, 2, 3], [0, 1, 4, 5]];
    assert!(matches!(check_macro(&pts4, &tets4, &[0, 0], 1), Err(BisectionError::NonManifoldEdge { .. })));
}

#[test]
fn bad_polycubes_are_rejected() {
    assert!(matches!(Polycube::new(&[]), Err(BisectionError::EmptyPolycube)));
    assert!(matches!(Polycube::new(&[[0, 0, 0], [0, 0, 0]]), Err(BisectionError::DuplicateCube { index: 1, first: 0, .. })));
    assert!(matches!(Polycube::new(&[[0, 0, 0], [2, 0, 0]]), Err(BisectionError::PolycubeNotConnected { index: 1, .. })));
    // Two cubes meeting along an edge only, joined through a third layer.
    let edge = [[0, 0, 0], [1, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1]];
    assert!(matches!(Polycube::new(&edge), Err(BisectionError::PolycubeNonManifoldEdge { .. })));
    // Two cubes meeting at a vertex only, joined elsewhere.
    let vertex = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0], [2, 1, 1], [1, 1, 1], [1, 1, 2], [0, 1, 2], [0, 0, 2], [0, 0, 1]];
    let r = Polycube::new(&vertex);
    assert!(r.is_err(), "{r:?}");
    assert!(matches!(Polycube::new(&[[1 << 21, 0, 0]]), Err(BisectionError::CubeOutOfRange { .. })));
}

#[test]
fn refining_a_non_leaf_is_a_typed_error() {
    let mut f = Polycube::new(&[[0, 0, 0]]).unwrap().forest();
    f.refine(&[0]).unwrap();
    let before = f.leaf_mesh();
    assert!(matches!(f.refine(&[0]), Err(BisectionError::NotALeaf { element: 0, .. })));
    assert!(matches!(f.refine(&[10_000]), Err(BisectionError::NotALeaf { .. })));
    assert!(matches!(f.coarsen(&[0], 1), Err(BisectionError::NotALeaf { .. })));
    assert_eq!(f.leaf_mesh(), before);
    let leaf = f.leaves()[0];
    assert_eq!(f.ancestors(leaf).last().copied(), Some(f.macro_of(leaf)));
}

#[test]
fn coarsening_everything_returns_to_the_macro_mesh() {
    let pc = Polycube::new(&torus()).unwrap();
    let mut f = pc.forest();
    let macro_mesh = f.leaf_mesh();
    for k in 0..6 {
        let leaves = f.leaves();
        let picked: Vec<u32> = leaves.iter().copied().skip(k).step_by(7).collect();
        f.refine_times(&picked, 2, &mut ()).unwrap();
    }
    assert!(f.n_leaves() > 1000);
    let all = f.leaves();
    let r = f.coarsen(&all, 255).unwrap();
    assert_eq!(r.removed_leaves, all.len() - 48);
    assert_eq!(f.leaf_mesh(), macro_mesh);
    assert_eq!(f.n_element_slots(), 48);
}
