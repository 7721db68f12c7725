//! Parameterizes one surface and prints what happened: `cargo run --release --example
//! param_probe -- SURFACE` with SURFACE an OBJ path or a synthetic shape name.
use meccano_core::param::{parameterize, shapes, ParamOptions};
use std::time::Instant;

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "bumpy".into());
    let (v, f) = if name.ends_with(".obj") { shapes::read_obj(&name).unwrap() } else { shapes::synthetic(&name, 4) };
    let t = Instant::now();
    match parameterize(&v, &f, &ParamOptions::default()) {
        Ok(m) => {
            let d = m.distortion();
            let all = d.last().unwrap();
            println!("{name}: {:.3}s bijective={} {:?}", t.elapsed().as_secs_f64(), m.is_bijective(), m.stats);
            println!("  area ratio {:?}\n  conformal {:?}", all.area_ratio, all.conformal);
            println!("  patch areas {:?}", d[..6].iter().map(|x| (x.area_fraction * 1000.0).round() / 1000.0).collect::<Vec<_>>());
        }
        Err(e) => println!("{name}: {:.3}s error: {e}", t.elapsed().as_secs_f64()),
    }
}
