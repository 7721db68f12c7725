//! Local Kossaczky refinement of the meccano until every boundary triangle approximates the
//! surface: its exact distance e(F) to the surface ([`super::length_error`]) is within a length
//! tolerance, or the paper's d(T) <= eps (Section 2, step 3). Each round tests only the
//! boundary faces of the leaves the previous round created; the others passed already and did
//! not change.

use super::approximation::{distance_at_gauss_points, mapped_corners, normal_deviation, within_one_star};
use super::length_error::ErrorIndex;
use crate::bisection::Forest;
use crate::error::{MeccanoError, Result};
use crate::param::boundary_map::BoundaryMap;
use rayon::prelude::*;

/// What a boundary face is measured against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaceBound {
    /// e(F), the largest distance between the mapped face and the surface over it, <= this
    /// length.
    Length(f64),
    /// The paper's d(T) <= this volume.
    Volume(f64),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptOptions {
    pub bound: FaceBound,
    /// Uniform bisections of the 6 Kuhn tetrahedra before adapting (3 per halving of h).
    pub min_level: u32,
    /// No leaf is refined beyond this level by d(T) or the fold test (a guard against surfaces
    /// the tolerance cannot be met on, e.g. a kink finer than the tolerance allows); the report
    /// says when it bit.
    pub max_level: u8,
    /// Largest angle (degrees) a mapped boundary face may turn from its mapped children
    /// (see [`normal_deviation`]); faces beyond it are refined whatever their distance. 180
    /// switches the test off.
    pub max_normal_angle: f64,
    /// The level cap of the length test, above `max_level`: a feature squeezed by the
    /// parameterization (area ratios of 1e-7 on the bunny's ears) needs bisections far below
    /// the size the fold test settles at. e(F) goes to 0 with the face's size (Pi is
    /// continuous and L interpolates it at the corners), so the test ends on its own; the cap
    /// only bounds the work on a map squeezed beyond it.
    pub max_error_level: u8,
    /// The refinement stops, flagging `AdaptStats::over_budget`, once the forest holds more
    /// leaves than this (usize::MAX: no limit).
    pub max_leaves: usize,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct AdaptStats {
    pub rounds: usize,
    /// The refinement stopped at `AdaptOptions::max_leaves`, before the tolerance was met.
    pub over_budget: bool,
    pub faces_tested: usize,
    /// Largest d(T) or e(F) (the measure of `bound`) over the final boundary faces.
    pub max_distance: f64,
    /// Boundary faces left above the tolerance because their leaf reached its level cap.
    pub faces_at_level_cap: usize,
}

/// Refines `forest` (on the meccano, a cube or polycube) until every boundary face meets the
/// bound. Faces already refined are tested again: a child's e(F) can be up to twice its
/// parent's, so every leaf the refinement (or its conformity closure) makes is measured.
///
/// Inputs: forest on the macro mesh of `map.domain()`, Pi, its error index, options;
/// `progress(round, leaves)` is told after each round.
/// Output: statistics; the forest holds the refined mesh.
pub fn refine_to_tolerance(forest: &mut Forest, map: &dyn BoundaryMap, index: &ErrorIndex, opts: &AdaptOptions, progress: &mut dyn FnMut(usize, usize)) -> Result<AdaptStats> {
    let mut stats = AdaptStats::default();
    if !(opts.max_normal_angle > 0.0 && opts.max_normal_angle <= 180.0) {
        return Err(MeccanoError::InvalidInput(format!("the fold angle must be in (0, 180] degrees, got {}", opts.max_normal_angle)));
    }
    if opts.min_level > 0 {
        forest.refine_times(&forest.leaves(), opts.min_level, &mut ())?;
    }
    let cos_max = opts.max_normal_angle.to_radians().cos();
    let (cap, tol) = match opts.bound {
        FaceBound::Length(e) => (opts.max_error_level, e),
        FaceBound::Volume(e) => (opts.max_level, e),
    };
    let measure = |tri, p| match opts.bound {
        FaceBound::Length(_) => index.face_error(tri, p),
        FaceBound::Volume(_) => distance_at_gauss_points(map, tri, p),
    };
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
                let far = level < cap && measure(tri, p)? > tol;
                let folded = level < opts.max_level && normal_deviation(map, tri, p)? < cos_max && !within_one_star(map, tri)?;
                Ok((far || folded).then_some(f.leaf))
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
        if forest.n_leaves() > opts.max_leaves {
            stats.over_budget = true;
            return Ok(stats);
        }
    }
    let all: Vec<f64> = forest
        .boundary_faces()
        .par_iter()
        .map(|f| {
            let tri = f.nodes.map(|n| forest.node_coords(n));
            measure(tri, mapped_corners(map, tri)?)
        })
        .collect::<Result<_>>()?;
    stats.max_distance = all.iter().copied().fold(0.0, f64::max);
    stats.faces_at_level_cap = all.iter().filter(|&&d| d > tol).count();
    Ok(stats)
}
