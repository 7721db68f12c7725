//! Parameterizes one surface and prints what happened: `cargo run --release --example
//! param_probe -- SURFACE` with SURFACE an OBJ path or a synthetic shape name.
use meccano_core::param::{parameterize, shapes, Labelling, ParamOptions};
use std::time::Instant;

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "bumpy".into());
    let (v, f) = if name.ends_with(".obj") { shapes::read_obj(&name).unwrap() } else { shapes::synthetic(&name, 4) };
    let t = Instant::now();
    let mut opts = ParamOptions::default();
    match std::env::args().nth(2).as_deref() {
        Some("flow") => opts.labellings = vec![Labelling::Flow],
        Some("central") => opts.labellings = vec![Labelling::Central],
        Some("tutte") => opts.labellings = vec![Labelling::TutteSphere],
        _ => {}
    }
    match parameterize(&v, &f, &opts) {
        Ok(m) => {
            let d = m.distortion();
            let all = d.last().unwrap();
            println!("{name}: {:.3}s bijective={} {:?}", t.elapsed().as_secs_f64(), m.is_bijective(), m.stats);
            println!("  area ratio {:?}\n  conformal {:?}", all.area_ratio, all.conformal);
            let n = 2_000_000;
            let mut state = 1u64;
            let q: Vec<[f64; 3]> = (0..n)
                .map(|_| {
                    let mut u = || {
                        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                        (state >> 11) as f64 / (1u64 << 53) as f64
                    };
                    let face = ((u() * 6.0) as u8).min(5);
                    let p = meccano_core::param::cube::from_face(face, [u(), u()]);
                    m.to_user(p)
                })
                .collect();
            let t = Instant::now();
            m.pi(&q).unwrap();
            println!("  Pi: {:.3e} points/s", n as f64 / t.elapsed().as_secs_f64());
            println!("  patch areas {:?}", d[..6].iter().map(|x| (x.area_fraction * 1000.0).round() / 1000.0).collect::<Vec<_>>());
        }
        Err(e) => println!("{name}: {:.3}s error: {e}", t.elapsed().as_secs_f64()),
    }
}
