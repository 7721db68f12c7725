//! Local Kossaczky refinement of the meccano until every boundary triangle approximates the
//! surface: d(T) <= eps (Section 2, step 3). Each round tests only the boundary faces of the
//! leaves the previous round created; the others passed already and did not change.

use super::approximation::{mapped_corners, normal_deviation, sampled_distance, within_one_star, SampleIndex};
use crate::param::boundary_map::BoundaryMap;
use crate::bisection::Forest;
use crate::error::{MeccanoError, Result};
use rayon::prelude::*;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptOptions {
    /// Absolute tolerance on d(T) (a volume).
    pub eps: f64,
    /// Uniform bisections of the 6 Kuhn tetrahedra before adapting (3 per halving of h).
    pub min_level: u32,
    /// No leaf is refined beyond this level (a guard against surfaces the tolerance cannot be
    /// met on, e.g. a kink finer than the tolerance allows); the report says when it bit.
    pub max_level: u8,
    /// Largest angle (degrees) a mapped boundary face may turn from its mapped children
    /// (see [`normal_deviation`]); faces beyond it are refined whatever their d(T). 180
    /// switches the test off.
    pub max_normal_angle: f64,
    /// A face is also refined when a surface sample (a vertex of the input) whose preimage lies
    /// in it is farther from the mapped face than this many times the face's longest edge,
    /// and farther than the distance scale of the tolerance, cbrt(eps) / 4. The ratio stays
    /// below 1/2 across a crease, so sharp edges do not refine without end; the floor keeps
    /// scan noise below the tolerance from refining either. Infinity switches it off.
    pub max_sample_ratio: f64,
    /// The level cap of that sample test, above `max_level`: a feature squeezed by the
    /// parameterization (area ratios of 1e-7 on the bunny's ears) needs bisections far below
    /// the size the other two tests settle at.
    pub max_feature_level: u8,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct AdaptStats {
    pub rounds: usize,
    pub faces_tested: usize,
    /// Largest d(T) over the final boundary faces.
    pub max_distance: f64,
    /// Boundary faces left above eps because their leaf reached `max_level`.
    pub faces_at_level_cap: usize,
}

/// Refines `forest` (on the meccano, a cube or polycube) until every boundary face has d(T) <= eps.
///
/// Inputs: forest on the macro mesh of `map.domain()`, Pi, options; `progress(round, leaves)`
/// is told after each round.
/// Output: statistics; the forest holds the refined mesh.
pub fn refine_to_tolerance(forest: &mut Forest, map: &dyn BoundaryMap, opts: &AdaptOptions, progress: &mut dyn FnMut(usize, usize)) -> Result<AdaptStats> {
    let mut stats = AdaptStats::default();
    if !(opts.max_sample_ratio > 0.0) {
        return Err(MeccanoError::InvalidInput(format!("the feature ratio must be > 0 (infinity switches its test off), got {}", opts.max_sample_ratio)));
    }
    if !(opts.max_normal_angle > 0.0 && opts.max_normal_angle <= 180.0) {
        return Err(MeccanoError::InvalidInput(format!("the fold angle must be in (0, 180] degrees, got {}", opts.max_normal_angle)));
    }
    if opts.min_level > 0 {
        forest.refine_times(&forest.leaves(), opts.min_level, &mut ())?;
    }
    let cos_max = opts.max_normal_angle.to_radians().cos();
    let samples = SampleIndex::new(&map.samples());
    let floor = 0.25 * opts.eps.cbrt();
    // An input vertex inside the face too far from the mapped face: a feature the face misses.
    let misses_feature = |far: f64, longest: f64| far > (opts.max_sample_ratio * longest).max(floor);
    // None = every leaf is a candidate (first round).
    let mut candidate: Option<Vec<bool>> = None;
    loop {
        let faces: Vec<_> = forest
            .boundary_faces()
            .into_iter()
            .filter(|f| candidate.as_ref().is_none_or(|c| c[f.leaf as usize]))
            .collect();
        stats.faces_tested += faces.len();
        let over: Vec<Option<u32>> = faces
            .par_iter()
            .map(|f| {
                let tri = f.nodes.map(|n| forest.node_coords(n));
                let level = forest.level(f.leaf);
                let p = mapped_corners(map, tri)?;
                let (d, far, longest) = sampled_distance(map, &samples, tri, p)?;
                let coarse = level < opts.max_level
                    && (d > opts.eps || (normal_deviation(map, tri, p)? < cos_max && !within_one_star(map, tri)?));
                let feature = level < opts.max_feature_level && misses_feature(far, longest);
                Ok((coarse || feature).then_some(f.leaf))
            })
            .collect::<Result<_>>()?;
        let mut marked: Vec<u32> = over.into_iter().flatten().collect();
        marked.dedup();
        if marked.is_empty() {
            break;
        }
        let new = forest.refine(&marked)?;
        stats.rounds += 1;
        let mut c = vec![false; forest.n_element_slots()];
        new.iter().for_each(|&e| c[e as usize] = true);
        candidate = Some(c);
        progress(stats.rounds, forest.n_leaves());
    }
    let all: Vec<(f64, f64, f64)> = forest
        .boundary_faces()
        .par_iter()
        .map(|f| {
            let tri = f.nodes.map(|n| forest.node_coords(n));
            sampled_distance(map, &samples, tri, mapped_corners(map, tri)?)
        })
        .collect::<Result<_>>()?;
    stats.max_distance = all.iter().map(|x| x.0).fold(0.0, f64::max);
    stats.faces_at_level_cap = all.iter().filter(|&&(d, far, longest)| d > opts.eps || misses_feature(far, longest)).count();
    Ok(stats)
}
