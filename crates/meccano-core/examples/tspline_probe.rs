//! Runs the T-spline of one meccano mesh in Rust alone (for profiling: perf, callgrind) and
//! prints the stage times and the figures:
//! `cargo run --release --example tspline_probe -- MESH.bin [quality_target] [quality_steps]`.
//! MESH.bin: u64 #nodes, u64 #tets, then the parametric nodes (#nodes x 3 f64), the physical
//! nodes (#nodes x 3 f64) and the tets (#tets x 4 u32), little endian; from a `meccano mesh`
//! VTU: `python -c "import sys, meshio, numpy as n; m = meshio.read(sys.argv[1]);
//! t = m.cells_dict['tetra']; open(sys.argv[2], 'wb').write(n.array([len(m.points), len(t)],
//! '<u8').tobytes() + n.asarray(m.point_data['parametric'], '<f8')[:, :3].tobytes() +
//! m.points.astype('<f8').tobytes() + t.astype('<u4').tobytes())" MESH.vtu MESH.bin`.
use meccano_core::tspline::repair::{tspline_of_mesh, Options};
use meccano_core::tspline::MeccanoVolume;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bytes = std::fs::read(&args[1]).expect("read MESH.bin");
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap()) as usize;
    let f64_at = |o: usize| f64::from_le_bytes(bytes[o..o + 8].try_into().unwrap());
    let (np, nt) = (u64_at(0), u64_at(8));
    let points = |from: usize| -> Vec<[f64; 3]> { (0..np).map(|i| [0, 1, 2].map(|d| f64_at(from + 8 * (3 * i + d)))).collect() };
    let par = points(16);
    let phys = points(16 + 24 * np);
    let t0 = 16 + 48 * np;
    let tets: Vec<[u32; 4]> = (0..nt).map(|i| [0, 1, 2, 3].map(|k| u32::from_le_bytes(bytes[t0 + 4 * (4 * i + k)..t0 + 4 * (4 * i + k) + 4].try_into().unwrap()))).collect();
    let mut opts = Options::default();
    if let Some(q) = args.get(2) {
        opts.quality_target = q.parse().expect("quality_target");
        if opts.quality_target > 0.0 {
            opts.max_rounds = 0;
        }
    }
    if let Some(s) = args.get(3) {
        opts.quality_steps = s.parse().expect("quality_steps");
    }
    let clock = Instant::now();
    let vol = MeccanoVolume::new(&par, &phys, &tets).expect("a meccano mesh");
    let out = tspline_of_mesh(&vol, &opts).expect("the T-spline");
    let secs = clock.elapsed().as_secs_f64();
    let n = out.jacobians.len();
    let below = out.jacobians.iter().filter(|j| j.sj_centre < 0.5).count();
    let err_max = out.node_errors.iter().fold(0.0f64, |m, &e| m.max(e));
    let err_rms = (out.node_errors.iter().map(|e| e * e).sum::<f64>() / out.node_errors.len() as f64).sqrt();
    println!("tspline_s={secs:.3}");
    println!("times {}", out.times.iter().map(|(k, v)| format!("{k} {v:.2}")).collect::<Vec<_>>().join(", "));
    println!("cells={n} control_points={}", out.spline.control.len());
    println!("min_scaled_jacobian={:.4}", out.jacobians.iter().map(|j| j.sj_min).fold(f64::INFINITY, f64::min));
    println!("pct_sj_below_0.5={:.3}", 100.0 * below as f64 / n as f64);
    println!("negative_cells={}", out.negative_after);
    println!("fit_max_rel={:.5} fit_rms_rel={:.6}", err_max / out.diagonal, err_rms / out.diagonal);
    // A fingerprint of the result, to compare runs (thread counts) bit for bit.
    let sum: f64 = out.spline.control.iter().flatten().sum();
    let bits = out.spline.control.iter().flatten().fold(0u64, |h, v| h.rotate_left(5) ^ v.to_bits());
    println!("control sum {sum:.17e} bits {bits:016x}");
    if let Some(q) = &out.quality {
        println!("quality {q:?}");
    }
}
