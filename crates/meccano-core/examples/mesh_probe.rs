//! Runs the meccano stages on one surface and prints where untangling gets stuck:
//! `cargo run --release --example mesh_probe -- SURFACE.obj [eps_rel] [min_level]`.
//! One mapping without retries (the sweep log, the boundary faces farthest from the input, the
//! inverted elements with their kinds of node), or with `PIPELINE=1` the whole `mesh_surface`
//! (quality by kind of element, parametric validity). `MEMORY=1` (with `PIPELINE=1`) prints each stage's peak memory; `GRID_ONLY=1` stops after the folded-grid
//! counts; `FILL_HOLES=1` closes holes first. Options, default as in `MeshOptions`:
//! SAMPLE_RATIO, MAX_LEVEL, MAX_ANGLE, SUS_EPS, SUS_TOL, SUS_SWEEPS, SUS_STALL, SUS_POWER,
//! SUS_WAKE, SUS_KAPPA (condition-number objective), POLISH_SWEEPS, COARSE_FROM, NEWTON_IT, MAP_ATTEMPTS,
//! LABELLING
//! (flow | tutte | central: the only labelling tried), ORIENTATIONS (solved), ORIENTATION_RANK.
use meccano_core::bisection::Polycube;
use meccano_core::geometry::bbox_diagonal;
use meccano_core::geometry::tet_mesh::boundary_faces;
use meccano_core::mesher::adapt::refine_to_tolerance;
use meccano_core::mesher::length_error::ErrorIndex;
use meccano_core::mesher::approximation::Tolerance;
use meccano_core::mesher::pipeline::{map_and_untangle, MeshOptions, SlideGuard, StageTimes};
use meccano_core::param::parameterize;
use meccano_core::surface::intake::{intake, IntakeOptions};
use meccano_core::surface::read_obj::read_obj;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let raw = read_obj(std::path::Path::new(&args[1])).unwrap();
    let f64s: Vec<[i64; 3]> = raw.f.iter().map(|t| t.map(|x| x as i64)).collect();
    let s = intake(&raw.v, &f64s, &IntakeOptions { self_intersections: false, fill_holes: std::env::var("FILL_HOLES").is_ok(), ..Default::default() }).surface;
    let eps_rel: f64 = args.get(2).map_or(2e-7, |a| a.parse().unwrap());
    let min_level: u32 = args.get(3).map_or(9, |a| a.parse().unwrap());
    let t = Instant::now();
    let mut popts = meccano_core::param::ParamOptions::default();
    if let Ok(l) = std::env::var("LABELLING") {
        use meccano_core::param::Labelling;
        popts.labellings = vec![match l.as_str() {
            "flow" => Labelling::Flow,
            "central" => Labelling::Central,
            _ => Labelling::TutteSphere,
        }];
    }
    if let Ok(r) = std::env::var("ORIENTATION_RANK") {
        popts.orientation_rank = r.parse().unwrap();
    }
    if let Ok(r) = std::env::var("ORIENTATIONS") {
        popts.orientations_solved = r.parse().unwrap();
    }
    if let Ok(r) = std::env::var("MAP_STRETCH_ITERATIONS") {
        popts.stretch_iterations = r.parse().unwrap();
    }
    let map = parameterize(&s.v, &s.f, &popts).unwrap();
    if let Some(r) = &map.stats.stretch {
        println!("stretch reweighting {:.2}s: L2 stretch per patch {:?} -> {:?}, iterations kept {:?}", map.stats.seconds_stretch, r.before.map(|x| (x * 100.0).round() / 100.0), r.after.map(|x| (x * 100.0).round() / 100.0), r.kept);
    }
    for d in map.distortion() {
        println!("labelling {} patch {:?}: area {:.3} conformal q50 {:.2} mean {:.2} q99 {:.1}; area ratio min {:.1e} q01 {:.1e} q50 {:.2}", map.stats.labelling, d.face, d.area_fraction, d.conformal.q50, d.conformal.mean, d.conformal.q99, d.area_ratio.min, d.area_ratio.q01, d.area_ratio.q50);
    }
    println!("param {:.2}s", t.elapsed().as_secs_f64());
    for n in [16, 32, 64, 128] {
        let (folded, at_edges) = meccano_core::param::distortion::folded_on_grid(&map, &s.v, &s.f, n).unwrap();
        println!("grid n={n}: {folded} mapped triangles folded against the surface ({at_edges} touch a cube edge)");
    }
    if std::env::var("GRID_ONLY").is_ok() {
        return;
    }
    let opts = options_from_env(eps_rel, min_level);
    if std::env::var("PIPELINE").is_ok() {
        let t = Instant::now();
        // BOUND_SLACK: keep the map to measure each boundary face's e(F) against the tolerance.
        let slack_map = std::env::var("BOUND_SLACK").is_ok().then_some(map);
        // MEMORY=1: the peak resident memory of each stage (VmHWM, reset at every stage change
        // through /proc/self/clear_refs), printed as the next stage starts.
        let memory = std::env::var("MEMORY").is_ok();
        let mut last_stage = String::from("param");
        let mut stage_peaks = |stage: &str, _: usize, _: usize| {
            if memory && stage != last_stage {
                println!("memory: {last_stage} peak {} MiB, now {} MiB", status_kib("VmHWM") / 1024, status_kib("VmRSS") / 1024);
                let _ = std::fs::write("/proc/self/clear_refs", "5");
                last_stage = stage.to_string();
            }
        };
        let result = meccano_core::mesher::pipeline::mesh_surface(&s.v, &s.f, &popts, &opts, &mut stage_peaks);
        if memory {
            println!("memory: {last_stage} and the report peak {} MiB", status_kib("VmHWM") / 1024);
        }
        match result {
            Ok(o) => {
                let (_, pinv) = meccano_core::geometry::quality::mesh_quality(&o.parametric, &o.tets);
                for (t, _) in pinv.iter().enumerate().filter(|(_, &b)| b).take(5) {
                    let tet = o.tets[t];
                    println!(
                        "  parametric inverted {t}: {:?} boundary {:?} sigma {:e}",
                        tet.map(|v| o.parametric[v as usize]),
                        tet.map(|v| o.boundary[v as usize]),
                        meccano_core::geometry::quality::sigma(&tet.map(|v| o.parametric[v as usize]))
                    );
                }
                // Where are the poor elements? By boundary vertices and whether one is on a cube edge.
                let (qual, _) = meccano_core::geometry::quality::mesh_quality(&o.points, &o.tets);
                let on_planes = |v: u32| {
                    let q = o.parametric[v as usize];
                    (0..3).filter(|&k| (q[k] - o.cube_origin[k]).abs() < 1e-9 * o.cube_edge || (q[k] - o.cube_origin[k] - o.cube_edge).abs() < 1e-9 * o.cube_edge).count()
                };
                let mut table = std::collections::BTreeMap::new();
                for (t, tet) in o.tets.iter().enumerate() {
                    let nb = tet.iter().filter(|&&v| o.boundary[v as usize]).count();
                    let edge = tet.iter().map(|&v| on_planes(v)).max().unwrap();
                    let e = table.entry((nb, edge)).or_insert((0usize, 0usize, 0.0f64));
                    e.0 += 1;
                    e.2 += qual[t].q1;
                    if qual[t].q1 < 0.3 {
                        e.1 += 1;
                    }
                }
                for ((nb, edge), (all, bad, sum)) in &table {
                    println!("  {nb} boundary vertices, max cube planes {edge}: {all} tets, {bad} below 0.3, mean q1 {:.3}", sum / *all as f64);
                }
                if let (Some(map), Some(rel)) = (&slack_map, opts.tolerance.is_length().then(|| match opts.tolerance { Tolerance::LengthRelative(r) => r, _ => f64::NAN })) {
                    bound_slack(map, &o, rel * o.diagonal, &qual);
                }
                println!(
                "pipeline: {} tets, inverted {}, min q1 {:.4}, mean q1 {:.4}, <0.3 {:.2}%, retries {}, sweeps {}, hausdorff {:?} / {:.1}, {:.1} s (sus {:.1} s), parametric inverted {}, orientation rank {} (distortion {:.3})",
                o.tets.len(), o.report.quality.inverted, o.report.quality.q1.min, o.report.quality.q1.mean, 100.0 * o.report.quality.q1.below[2].1 as f64 / o.tets.len() as f64, o.untangle_retries, o.sus_sweeps, o.hausdorff, o.diagonal, t.elapsed().as_secs_f64(), o.times.sus, pinv.iter().filter(|&&b| b).count(), o.orientation_rank, o.mean_conformal_distortion
            )
            }
            Err(e) => println!("pipeline failed: {e} ({:.1} s)", t.elapsed().as_secs_f64()),
        }
        return;
    }
    let diag = bbox_diagonal(&s.v);
    let eps = opts.tolerance.absolute(diag).unwrap();
    let mut forest = Polycube::new(&[[0, 0, 0]]).unwrap().forest();
    let index = ErrorIndex::new(&map);
    if std::env::var("QUALITY_RETRY").is_ok() {
        // With the length bound in SUS: refine the leaves of the elements below q1 0.3 that
        // touch the boundary, three bisections, meet the tolerance again, map again.
        let bound = opts.tolerance.is_length().then_some(eps * 1.0);
        let adapt = opts.adapt(eps * opts.refine_fraction);
        // UNION_EPS_REL: d(T) to that tolerance first, then the length test on the same forest
        // (a face is then within both).
        if let Ok(x) = std::env::var("UNION_EPS_REL") {
            let vol = x.parse::<f64>().unwrap() * diag.powi(3);
            let by_volume = meccano_core::mesher::adapt::AdaptOptions { bound: meccano_core::mesher::adapt::FaceBound::Volume(vol), ..adapt };
            refine_to_tolerance(&mut forest, &map, &index, &by_volume, &mut |_, _| {}).unwrap();
        }
        refine_to_tolerance(&mut forest, &map, &index, &meccano_core::mesher::adapt::AdaptOptions { min_level: if std::env::var("UNION_EPS_REL").is_ok() { 0 } else { adapt.min_level }, ..adapt }, &mut |_, _| {}).unwrap();
        let rounds: usize = std::env::var("QUALITY_ROUNDS").map_or(4, |r| r.parse().unwrap());
        for round in 0..rounds {
            let a = map_and_untangle(&map, &forest, &opts, SlideGuard::CubeFaces, &index, bound, &mut StageTimes::default(), &mut |_, _, _| {}).unwrap();
            let (qual, _) = meccano_core::geometry::quality::mesh_quality(&a.outcome.points, &a.tets);
            let mean = qual.iter().map(|q| q.q1).sum::<f64>() / qual.len() as f64;
            let min = qual.iter().map(|q| q.q1).fold(1.0, f64::min);
            let mut bad: Vec<u32> = (0..a.tets.len()).filter(|&t| qual[t].q1 < 0.3 && a.tets[t].iter().any(|&v| a.boundary[v as usize])).map(|t| a.leaf_of_tet[t]).collect();
            bad.sort_unstable();
            bad.dedup();
            let interior_bad = (0..a.tets.len()).filter(|&t| qual[t].q1 < 0.3 && !a.tets[t].iter().any(|&v| a.boundary[v as usize])).count();
            println!("quality retry {round}: {} tets, inverted {}, min q1 {min:.4}, mean q1 {mean:.4}, boundary leaves below 0.3: {}, interior elements below 0.3: {interior_bad}", a.tets.len(), a.outcome.log.last().unwrap().inverted, bad.len());
            bad.retain(|&e| forest.is_leaf(e));
            if bad.is_empty() {
                break;
            }
            forest.refine_times(&bad, 3, &mut ()).unwrap();
            refine_to_tolerance(&mut forest, &map, &index, &meccano_core::mesher::adapt::AdaptOptions { min_level: 0, ..adapt }, &mut |_, _| {}).unwrap();
        }
        return;
    }
    refine_to_tolerance(&mut forest, &map, &index, &opts.adapt(eps), &mut |_, _| {}).unwrap();
    let t = Instant::now();
    let attempt = map_and_untangle(&map, &forest, &opts, SlideGuard::CubeFaces, &index, None, &mut StageTimes::default(), &mut |_, _, _| {}).unwrap();
    let (unit, tets, boundary, out) = (attempt.unit, attempt.tets, attempt.boundary, attempt.outcome);
    let n = unit.len();
    println!("tets {} nodes {} boundary {}", tets.len(), n, boundary.iter().filter(|&&b| b).count());
    triangle_quality_by_face(&map, &forest, &unit, &tets, &out.points);

    println!("mapping and sus {:.2}s stop {:?}", t.elapsed().as_secs_f64(), out.stop);
    // The slides seen from the cube: parametric elements they invert, and whether the
    // parametric untangling (boundary fixed) repairs them.
    {
        let (_, pinv) = meccano_core::geometry::quality::mesh_quality(&unit, &tets);
        let cube_kind = |q: [f64; 3]| (0..3).filter(|&k| q[k] == 0.0 || q[k] == 1.0).count();
        println!("parametric inverted after the slides: {}", pinv.iter().filter(|&&b| b).count());
        for (t, tet) in tets.iter().enumerate().filter(|(t, _)| pinv[*t]).take(12) {
            let kinds: Vec<usize> = tet.iter().map(|&v| if boundary[v as usize] { cube_kind(unit[v as usize]) } else { 0 }).collect();
            println!("  parametric inverted {t}: kinds {kinds:?} level {} unit {:?}", forest.level(attempt.leaf_of_tet[t]), tet.map(|v| unit[v as usize].map(|c| (c * 1e4).round() / 1e4)));
        }
        match meccano_core::mesher::parametric::untangle_parametric(unit.clone(), &tets) {
            Ok(_) => println!("parametric untangling: valid"),
            Err(e) => println!("parametric untangling: {e}"),
        }
    }
    for r in out.log.iter() {
        println!(
            "  sweep {:3} delta {:.2e} inverted {:5} min_q1 {:.4} mean_q1 {:.4} visited {} moved {} {:.3} s",
            r.sweep, r.delta, r.inverted, r.min_q1, r.mean_q1, r.visited_nodes, r.moved_nodes, r.seconds
        );
    }
    {
        let bf0 = boundary_faces(&tets);
        let (bv, bf) = meccano_core::mesher::pipeline::boundary_surface(&out.points, &tets);
        println!("hausdorff after SUS {:?} (diag {diag})", meccano_core::geometry::distance::sampled_hausdorff(&bv, &bf, &s.v, &s.f));
        // The boundary faces farthest from the input surface (centroid and edge midpoints).
        let index = meccano_core::geometry::distance::TriangleIndex::new(&s.v, &s.f);
        let mut far: Vec<(f64, usize)> = bf0
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let p = f.map(|v| out.points[v as usize]);
                let probes = [
                    [0, 1, 2].map(|k| (p[0][k] + p[1][k] + p[2][k]) / 3.0),
                    [0, 1, 2].map(|k| (p[0][k] + p[1][k]) / 2.0),
                    [0, 1, 2].map(|k| (p[1][k] + p[2][k]) / 2.0),
                    [0, 1, 2].map(|k| (p[2][k] + p[0][k]) / 2.0),
                ];
                (index.distances(&probes).into_iter().fold(0.0, f64::max), i)
            })
            .collect();
        far.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
        for &(d, i) in far.iter().take(6) {
            let f = bf0[i];
            let p = f.map(|v| out.points[v as usize]);
            let e = |a: usize, b: usize| meccano_core::geometry::norm(meccano_core::geometry::sub(p[a], p[b]));
            println!("  far face {i}: {d:.2} from the input; edges {:.2} {:.2} {:.2}; at {:?}; unit {:?}", e(0, 1), e(1, 2), e(2, 0), p[0].map(|c| c.round()), f.map(|v| unit[v as usize]));
        }
    }
    // Mapped boundary faces: normals, and per node the largest angle between normals of faces
    // around it (a node whose faces fold by > 90 degrees has a thin or empty kernel).
    let bf = boundary_faces(&tets);
    let normal = |f: &[u32; 3]| {
        let p = f.map(|v| out.points[v as usize]);
        let n = meccano_core::geometry::cross(meccano_core::geometry::sub(p[1], p[0]), meccano_core::geometry::sub(p[2], p[0]));
        let l = meccano_core::geometry::norm(n);
        n.map(|c| c / l)
    };
    let normals: Vec<[f64; 3]> = bf.iter().map(normal).collect();
    let mut node_faces: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, f) in bf.iter().enumerate() {
        for &v in f {
            node_faces[v as usize].push(i);
        }
    }
    let spread = |v: usize| {
        let fs = &node_faces[v];
        let mut worst: f64 = 1.0;
        for a in fs {
            for b in fs {
                worst = worst.min(meccano_core::geometry::dot(normals[*a], normals[*b]));
            }
        }
        worst.clamp(-1.0, 1.0).acos().to_degrees()
    };
    let mut spreads: Vec<f64> = (0..n).filter(|&v| boundary[v]).map(spread).collect();
    spreads.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let q = |p: f64| spreads[((spreads.len() - 1) as f64 * p) as usize];
    println!("normal spread at boundary nodes: q50 {:.1} q90 {:.1} q99 {:.1} max {:.1}; > 90: {}", q(0.5), q(0.9), q(0.99), q(1.0), spreads.iter().filter(|&&s| s > 90.0).count());
    // Where are the inverted ones?
    let cube_kind = |q: [f64; 3]| (0..3).filter(|&k| q[k] == 0.0 || q[k] == 1.0).count();
    let inv = &out.inverted;
    let input_index = meccano_core::geometry::distance::TriangleIndex::new(&s.v, &s.f);
    for (t, tet) in tets.iter().enumerate().filter(|(t, _)| inv[*t]) {
        let kinds: Vec<usize> = tet.iter().map(|&v| if boundary[v as usize] { cube_kind(unit[v as usize]) } else { 0 }).collect();
        let vol = meccano_core::geometry::quality::sigma(&tet.map(|v| out.points[v as usize]));
        let uvol = meccano_core::geometry::quality::sigma(&tet.map(|v| unit[v as usize]));
        let sp: Vec<String> = tet.iter().map(|&v| if boundary[v as usize] { format!("{:.0}", spread(v as usize)) } else { "-".into() }).collect();
        println!(
            "  inverted tet {t}: kinds {kinds:?} sigma {vol:.3e} unit sigma {uvol:.3e} spreads {sp:?} at {:?} unit {:?}",
            out.points[tet[0] as usize].map(|c| (c * 1000.0).round() / 1000.0),
            unit[tet[0] as usize]
        );
        // Its boundary face against the input surface, and its inner vertex inside or outside.
        let side = |p: [f64; 3]| {
            let c = input_index.closest(p).unwrap();
            let tri = s.f[c.triangle as usize].map(|v| s.v[v as usize]);
            let n = meccano_core::geometry::cross(meccano_core::geometry::sub(tri[1], tri[0]), meccano_core::geometry::sub(tri[2], tri[0]));
            (n, meccano_core::geometry::dot(meccano_core::geometry::sub(p, c.point), n).signum() * c.distance)
        };
        for k in 0..4 {
            let face = [tet[(k + 1) % 4], tet[(k + 2) % 4], tet[(k + 3) % 4]];
            if face.iter().all(|&v| boundary[v as usize]) {
                let p = face.map(|v| out.points[v as usize]);
                let c = [0, 1, 2].map(|i| (p[0][i] + p[1][i] + p[2][i]) / 3.0);
                let fnrm = meccano_core::geometry::cross(meccano_core::geometry::sub(p[1], p[0]), meccano_core::geometry::sub(p[2], p[0]));
                let (n, _) = side(c);
                let cosang = meccano_core::geometry::dot(fnrm, n) / meccano_core::geometry::norm(fnrm) / meccano_core::geometry::norm(n);
                let e = |a: usize, b: usize| meccano_core::geometry::norm(meccano_core::geometry::sub(p[a], p[b]));
                println!("    face {face:?}: angle to the input surface {:.0} deg, edges {:.2} {:.2} {:.2}", cosang.clamp(-1.0, 1.0).acos().to_degrees(), e(0, 1), e(1, 2), e(2, 0));
            } else if !boundary[tet[k] as usize] {
                let (_, d) = side(out.points[tet[k] as usize]);
                println!("    inner vertex {}: signed distance to the input {d:.3} (negative: inside)", tet[k]);
            }
        }
    }
}

/// The pipeline's default options, changed by the environment (see the top of this file).
fn options_from_env(eps_rel: f64, min_level: u32) -> MeshOptions {
    let var = |name: &str| std::env::var(name).ok().map(|v| v.parse::<f64>().unwrap_or_else(|_| panic!("{name}={v} is not a number")));
    let mut o = MeshOptions { tolerance: Tolerance::Relative(eps_rel), min_level, ..Default::default() };
    if let Some(x) = var("MAX_ERROR_REL") {
        o.tolerance = Tolerance::LengthRelative(x);
    }
    if let Some(x) = var("MAX_LEVEL") {
        o.max_level = x as u8;
    }
    if let Some(x) = var("MAX_ANGLE") {
        o.max_normal_angle = x;
    }
    if let Some(x) = var("SUS_EPS") {
        o.sus.epsilon = x;
    }
    if let Some(x) = var("SUS_TOL") {
        o.sus.tolerance = x;
    }
    if let Some(x) = var("SUS_SWEEPS") {
        o.sus.max_sweeps = x as usize;
    }
    if let Some(x) = var("SUS_STALL") {
        o.sus.stall_sweeps = x as usize;
    }
    if let Some(x) = var("SUS_POWER") {
        o.sus.power = x;
    }
    if let Some(x) = var("SUS_WAKE") {
        o.sus.wake_fraction = x;
    }
    if let Some(x) = var("MAP_ATTEMPTS") {
        o.map_attempts = x as usize;
    }
    if let Some(x) = var("NEWTON_IT") {
        o.sus.newton.max_iterations = x as usize;
    }
    if let Some(x) = var("REFINE_FRACTION") {
        o.refine_fraction = x;
    }
    if let Some(x) = var("COARSE_FROM") {
        o.coarse_start_from = x as u32;
    }
    if let Some(x) = var("POLISH_SWEEPS") {
        o.polish_sweeps = x as usize;
    }
    if std::env::var("SUS_KAPPA").is_ok() {
        o.sus.metric = meccano_core::sus::objective::Metric::ConditionNumber;
    }
    o
}

/// Mean shape (2-D mean ratio) of the boundary triangles per cube face, as Pi maps the Kuhn
/// nodes (before SUS) and after SUS's slides: how much of the boundary's poor shape the map
/// makes and how much the slides undo.
fn triangle_quality_by_face(map: &dyn meccano_core::param::boundary_map::BoundaryMap, forest: &meccano_core::bisection::Forest, unit: &[[f64; 3]], tets: &[[u32; 4]], after: &[[f64; 3]]) {
    use meccano_core::geometry::{cross, dot, norm, sub};
    let shape = |p: [[f64; 3]; 3]| {
        let a = 0.5 * norm(cross(sub(p[1], p[0]), sub(p[2], p[0])));
        let l2: f64 = (0..3)
            .map(|i| {
                let d = sub(p[(i + 1) % 3], p[i]);
                dot(d, d)
            })
            .sum();
        4.0 * 3f64.sqrt() * a / l2
    };
    let face_of = |f: [[f64; 3]; 3]| (0..6).find(|&k| f.iter().all(|q| q[k % 3] == (k / 3) as f64)).unwrap_or(6);
    let leaves = forest.leaf_mesh();
    let before: Vec<[[f64; 3]; 3]> = boundary_faces(&leaves.tets).iter().map(|f| f.map(|v| leaves.points[v as usize])).collect();
    let flat: Vec<[f64; 3]> = before.iter().flatten().copied().collect();
    let mapped = map.map_points(&flat).unwrap();
    let mut stats = [[0.0f64; 4]; 7];
    for (i, f) in before.iter().enumerate() {
        let k = face_of(*f);
        stats[k][0] += 1.0;
        stats[k][1] += shape([mapped[3 * i], mapped[3 * i + 1], mapped[3 * i + 2]]);
    }
    for f in boundary_faces(tets) {
        let k = face_of(f.map(|v| unit[v as usize]));
        stats[k][2] += 1.0;
        stats[k][3] += shape(f.map(|v| after[v as usize]));
    }
    for (k, s) in stats.iter().enumerate().filter(|(_, s)| s[0] + s[2] > 0.0) {
        println!("  cube face {k}: {} triangles, mean shape mapped {:.3}, after SUS {:.3}", s[0], s[1] / s[0].max(1.0), s[3] / s[2].max(1.0));
    }
}

/// How much room the length bound leaves the slides: e(F) / tolerance over the boundary faces,
/// and for the worst elements the tightest face at their boundary nodes.
fn bound_slack(map: &dyn meccano_core::param::boundary_map::BoundaryMap, o: &meccano_core::mesher::pipeline::MeshOutput, tol: f64, qual: &[meccano_core::geometry::quality::TetQuality]) {
    let index = ErrorIndex::new(map);
    let faces = boundary_faces(&o.tets);
    let e: Vec<f64> = faces.iter().map(|f| index.face_error(f.map(|v| o.unit[v as usize]), f.map(|v| o.points[v as usize])).unwrap() / tol).collect();
    let edges = [0.0, 0.5, 0.8, 0.9, 0.95, 0.99, 1.0, f64::INFINITY];
    let counts: Vec<usize> = edges.windows(2).map(|w| e.iter().filter(|&&x| x >= w[0] && x < w[1]).count()).collect();
    println!("bound slack: {} boundary faces, e(F)/tol in [0,.5) [.5,.8) [.8,.9) [.9,.95) [.95,.99) [.99,1) >=1: {:?}, max {:.6}", faces.len(), counts, e.iter().copied().fold(0.0, f64::max));
    let mut at_node = vec![0.0f64; o.points.len()];
    for (f, &x) in faces.iter().zip(&e) {
        for &v in f {
            at_node[v as usize] = at_node[v as usize].max(x);
        }
    }
    let mut order: Vec<usize> = (0..o.tets.len()).collect();
    order.sort_by(|&a, &b| qual[a].q1.total_cmp(&qual[b].q1));
    for &t in order.iter().take(15) {
        let tight: Vec<String> = o.tets[t].iter().map(|&v| if o.boundary[v as usize] { format!("{:.2}", at_node[v as usize]) } else { "-".into() }).collect();
        println!("  q1 {:.3}: tightest face at each boundary node, e(F)/tol {tight:?}", qual[t].q1);
    }
}

/// A field of /proc/self/status in KiB (0 if absent).
fn status_kib(field: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with(field)).and_then(|l| l.split_whitespace().nth(1)?.parse().ok()))
        .unwrap_or(0)
}
