//! Where a polycube mesh gets stuck: `cargo run --release --example polycube_probe -- SURFACE.obj MAP.q CUBES [eps_rel]`.
//! SURFACE.obj is the solid in the frame the map was made in (turned), MAP.q one polycube point
//! per vertex (whitespace rows), CUBES the cubes' integer corners. Refines to the tolerance, maps
//! once (no retries) and prints the inverted elements: their polycube positions, where each
//! boundary node lies (chart, edge, corner), the conformal distortion of the surface triangles
//! Pi takes them to, and the leaf levels.
use meccano_core::bisection::Polycube;
use meccano_core::geometry::bbox_diagonal;
use meccano_core::mesher::adapt::refine_to_tolerance;
use meccano_core::mesher::approximation::Tolerance;
use meccano_core::mesher::pipeline::{map_and_untangle, MeshOptions, SlideGuard, StageTimes};
use meccano_core::param::polycube::{Place, PolycubeBoundary};
use meccano_core::param::polycube_map::{PolycubeMap, PolycubePlacement};
use meccano_core::surface::read_obj::read_obj;

fn rows(path: &str) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// sigma1 / sigma2 of the affine map from a surface triangle to its polycube image.
fn distortion(p: [[f64; 3]; 3], q: [[f64; 3]; 3]) -> f64 {
    use meccano_core::geometry::{cross, dot, norm, sub};
    let (e1, e2) = (sub(p[1], p[0]), sub(p[2], p[0]));
    let l1 = norm(e1);
    let x = e1.map(|c| c / l1);
    let n = cross(e1, e2);
    let y = cross(n, x);
    let y = y.map(|c| c / norm(y));
    let (f1, f2) = (sub(q[1], q[0]), sub(q[2], q[0]));
    // 2D coords of the surface triangle, 3D images: J = [f1 f2] [a b]^-1
    let (a, b) = ([l1, 0.0], [dot(e2, x), dot(e2, y)]);
    let det = a[0] * b[1] - a[1] * b[0];
    let inv = [[b[1] / det, -b[0] / det], [-a[1] / det, a[0] / det]];
    let j: Vec<[f64; 2]> = (0..3)
        .map(|k| {
            [
                f1[k] * inv[0][0] + f2[k] * inv[1][0],
                f1[k] * inv[0][1] + f2[k] * inv[1][1],
            ]
        })
        .collect();
    let (mut g11, mut g12, mut g22) = (0.0, 0.0, 0.0);
    for r in &j {
        g11 += r[0] * r[0];
        g12 += r[0] * r[1];
        g22 += r[1] * r[1];
    }
    let tr = g11 + g22;
    let d = ((g11 - g22).powi(2) + 4.0 * g12 * g12).sqrt();
    (((tr + d) / (tr - d).max(1e-300)).sqrt()).min(1e12)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let raw = read_obj(std::path::Path::new(&args[1])).unwrap();
    let v = raw.v.clone();
    let f: Vec<[u32; 3]> = raw.f.iter().map(|t| t.map(|x| x as u32)).collect();
    let q: Vec<[f64; 3]> = rows(&args[2]).iter().map(|r| [r[0], r[1], r[2]]).collect();
    let cubes: Vec<[i32; 3]> = rows(&args[3])
        .iter()
        .map(|r| [r[0] as i32, r[1] as i32, r[2] as i32])
        .collect();
    let eps_rel: f64 = args.get(4).map_or(2e-7, |a| a.parse().unwrap());
    let boundary = PolycubeBoundary::new(&cubes).unwrap();
    let map =
        PolycubeMap::from_vertex_map(boundary.clone(), &v, &f, &q, PolycubePlacement::default())
            .unwrap();
    let dist: Vec<f64> = map
        .f
        .iter()
        .map(|t| distortion(t.map(|i| v[i as usize]), t.map(|i| q[i as usize])))
        .collect();
    let mut opts = MeshOptions {
        tolerance: Tolerance::Relative(eps_rel),
        ..Default::default()
    };
    if let Ok(a) = std::env::var("MAX_ANGLE") {
        opts.max_normal_angle = a.parse().unwrap();
    }
    if let Ok(a) = std::env::var("MAX_LEVEL") {
        opts.max_level = a.parse().unwrap();
    }
    let eps = opts.tolerance.absolute(bbox_diagonal(&v)).unwrap();
    let mut forest = Polycube::new(&cubes).unwrap().forest();
    let aopts = meccano_core::mesher::adapt::AdaptOptions {
        min_level: meccano_core::mesher::pipeline::uniform_levels(opts.min_level, &cubes),
        ..opts.adapt(eps)
    };
    let index = meccano_core::mesher::length_error::ErrorIndex::new(&map);
    let st = refine_to_tolerance(&mut forest, &map, &index, &aopts, &mut |_, _| {}).unwrap();
    println!("refined: {} leaves, {st:?}", forest.n_leaves());
    let mut hist = std::collections::BTreeMap::new();
    for l in forest.leaves() {
        *hist.entry(forest.level(l)).or_insert(0usize) += 1;
    }
    println!("leaf levels: {hist:?}");
    let att = map_and_untangle(
        &map,
        &forest,
        &opts,
        SlideGuard::CubeFaces,
        &index,
        None,
        &mut StageTimes::default(),
        &mut |_, _, _| {},
    )
    .unwrap();
    let o = &att.outcome;
    println!(
        "tets {} inverted after mapping {} final {} stop {:?}",
        att.tets.len(),
        o.log[0].inverted,
        o.log.last().unwrap().inverted,
        o.stop
    );
    let place = |p: [f64; 3]| match boundary.place(p) {
        Place::Face(c) => format!("F{c}"),
        Place::Edge { charts, axis } => format!("E{charts:?}{}", ['x', 'y', 'z'][axis]),
        Place::Corner => "C".into(),
        Place::Off => "-".into(),
    };
    let mut shown = 0;
    for (t, tet) in att.tets.iter().enumerate().filter(|(t, _)| o.inverted[*t]) {
        let leaf = att.leaf_of_tet[t];
        let nodes: Vec<String> = tet
            .iter()
            .map(|&n| {
                let u = att.unit[n as usize];
                if att.boundary[n as usize] {
                    let (_, tri) = map.pi(&[u]).unwrap();
                    format!("{} {:.4?} d{:.1}", place(u), u, dist[tri[0] as usize])
                } else {
                    format!("in {:.4?}", u)
                }
            })
            .collect();
        println!(
            "  inv {t} level {}: {}",
            forest.level(leaf),
            nodes.join(" | ")
        );
        shown += 1;
        if shown > 40 {
            break;
        }
    }
    // distortion where the map is worst
    let mut idx: Vec<usize> = (0..f.len()).collect();
    idx.sort_by(|&a, &b| dist[b].partial_cmp(&dist[a]).unwrap());
    for &t in idx.iter().take(12) {
        let c = f[t].map(|i| q[i as usize]);
        let cen = [0, 1, 2].map(|k| (c[0][k] + c[1][k] + c[2][k]) / 3.0);
        println!(
            "  worst triangle {t}: sigma ratio {:.1} at polycube {:.3?} {}",
            dist[t],
            cen,
            place(cen)
        );
    }
}
