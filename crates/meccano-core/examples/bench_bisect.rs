//! Bisection engine benchmark (run by `benchmarks/bench_bisect.py`).
//!
//! `bench_bisect uniform [min_leaves]`: uniform refinement of one Kuhn cube to >= min_leaves
//! (default 10 million) leaves; prints the rate and the peak resident memory per leaf.
//! `bench_bisect local [min_leaves]`: refinement of one cube toward a sphere (centre 0.5,
//! radius 0.3) to >= min_leaves (default 3 million), then coarsening back to the macro mesh.
//! Times cover the engine calls only (not the marking loops of this driver).

use meccano_core::bisection::{Forest, Polycube};
use std::time::Instant;

fn peak_rss_bytes() -> usize {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<usize>().ok())
        .map_or(0, |kb| kb * 1024)
}

fn uniform(min_leaves: usize) {
    let mut f = Polycube::new(&[[0, 0, 0]]).unwrap().forest();
    let mut seconds = 0.0;
    let start_leaves = f.n_leaves();
    while f.n_leaves() < min_leaves {
        let leaves = f.leaves();
        let t = Instant::now();
        f.refine(&leaves).unwrap();
        seconds += t.elapsed().as_secs_f64();
    }
    let n = f.n_leaves();
    println!("uniform: {} leaves, {} nodes, {} element slots, level {}", n, f.n_nodes(), f.n_element_slots(), f.level(f.leaves()[0]));
    println!("uniform: refine time {seconds:.3} s; forest heap {:.1} bytes/leaf", f.memory_bytes() as f64 / n as f64);
    // Peak of refinement (forest + the marks and results of the calls), before any extraction.
    let refine_peak = peak_rss_bytes() as f64 / n as f64;
    let t = Instant::now();
    let m = f.leaf_mesh();
    println!("uniform: leaf-mesh extraction {:.3} s ({} tets); peak RSS with the extracted mesh {:.1} bytes/leaf",
        t.elapsed().as_secs_f64(), m.tets.len(), peak_rss_bytes() as f64 / n as f64);
    drop(m);
    println!("uniform_tets_per_s={:.0}", (n - start_leaves) as f64 / seconds);
    println!("bytes_per_leaf={refine_peak:.1}");
}

/// Whether the tetrahedron's bounding box meets the sphere surface.
fn touches_sphere(f: &Forest, e: u32, c: [f64; 3], r: f64) -> bool {
    let p = f.vertices(e).map(|v| f.node_coords(v));
    let (mut near, mut far) = (0.0, 0.0);
    for k in 0..3 {
        let lo = p.iter().map(|q| q[k]).fold(f64::INFINITY, f64::min);
        let hi = p.iter().map(|q| q[k]).fold(f64::NEG_INFINITY, f64::max);
        let d_near = if c[k] < lo { lo - c[k] } else if c[k] > hi { c[k] - hi } else { 0.0 };
        let d_far = (c[k] - lo).abs().max((hi - c[k]).abs());
        near += d_near * d_near;
        far += d_far * d_far;
    }
    near <= r * r && far >= r * r
}

fn local(min_leaves: usize) {
    let mut f = Polycube::new(&[[0, 0, 0]]).unwrap().forest();
    let (c, r) = ([0.5, 0.5, 0.5], 0.3);
    let mut seconds = 0.0;
    let mut candidates = f.leaves();
    let mut rounds = 0;
    let start_leaves = f.n_leaves();
    while f.n_leaves() < min_leaves {
        let marked: Vec<u32> = candidates.iter().copied().filter(|&e| f.is_leaf(e) && touches_sphere(&f, e, c, r)).collect();
        if marked.is_empty() {
            break;
        }
        let t = Instant::now();
        candidates = f.refine(&marked).unwrap();
        seconds += t.elapsed().as_secs_f64();
        rounds += 1;
    }
    let n = f.n_leaves();
    let levels = f.leaves().iter().map(|&e| f.level(e)).max().unwrap();
    println!("local: {n} leaves after {rounds} rounds, max level {levels}, refine time {seconds:.3} s");
    println!("local: forest heap {:.1} bytes/leaf, peak RSS {:.1} bytes/leaf", f.memory_bytes() as f64 / n as f64, peak_rss_bytes() as f64 / n as f64);
    println!("local_tets_per_s={:.0}", (n - start_leaves) as f64 / seconds);

    // Everything may coarsen, as far as it goes: one call.
    let leaves = f.leaves();
    let t = Instant::now();
    f.coarsen(&leaves, 255).unwrap();
    let seconds = t.elapsed().as_secs_f64();
    println!("local: coarsened back to {} leaves in one call, {seconds:.3} s", f.n_leaves());
    println!("coarsen_tets_per_s={:.0}", (n - f.n_leaves()) as f64 / seconds);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map(String::as_str).unwrap_or("uniform");
    let n = args.get(2).and_then(|s| s.parse().ok());
    match mode {
        "uniform" => uniform(n.unwrap_or(10_000_000)),
        "local" => local(n.unwrap_or(3_000_000)),
        other => eprintln!("unknown mode {other}: use uniform or local"),
    }
}
