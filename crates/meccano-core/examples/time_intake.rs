//! Stage timings of surface intake on one OBJ file (for profiling; the benchmark with the peer
//! comparison is benchmarks/bench_check.py):
//!     cargo run --release -p meccano-core --example time_intake -- data/surfaces/nefertiti.obj
use meccano_core::surface::{clean, intersect, read_obj, topology, validate};
use meccano_core::surface::{intake, IntakeOptions};
use std::time::Instant;

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: time_intake SURFACE.obj");
        std::process::exit(2);
    };
    let t = Instant::now();
    let s = match read_obj::read_obj(std::path::Path::new(&path)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    println!("read               {:8.1} ms", ms(t));
    let t = Instant::now();
    let c = clean::clean(&s.v, &s.f, 1e-7);
    println!("clean              {:8.1} ms", ms(t));
    let t = Instant::now();
    let _ = validate::degenerate_faces(&c.v, &c.f);
    println!("degenerate         {:8.1} ms", ms(t));
    let t = Instant::now();
    let e = topology::Edges::new(&c.f);
    println!("edges              {:8.1} ms", ms(t));
    let t = Instant::now();
    let _ = topology::non_manifold_vertices(c.v.len(), &c.f);
    println!("non-manifold verts {:8.1} ms", ms(t));
    let t = Instant::now();
    let o = topology::orient(&c.v, &c.f, &e);
    println!("orient             {:8.1} ms", ms(t));
    let t = Instant::now();
    let _ = topology::boundary_loops(&o.f, &e);
    let _ = topology::components(c.v.len(), &o.f);
    println!("loops, components  {:8.1} ms", ms(t));
    let t = Instant::now();
    let pairs = intersect::self_intersections(&c.v, &o.f, &vec![false; o.f.len()]);
    println!("self-intersections {:8.1} ms ({} pairs)", ms(t), pairs.len());
    let fi: Vec<[i64; 3]> = s.f.iter().map(|t| t.map(|k| k as i64)).collect();
    let t = Instant::now();
    let r = intake(&s.v, &fi, &IntakeOptions::default());
    println!("intake (all)       {:8.1} ms ({} defects)", ms(t), r.report.defects.len());
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
