//! Where the inner nodes of a fine uniform meccano mesh start before the harmonic relocation:
//! on the mesh of the forest's elements a few levels up, mapped and untangled first, and
//! carried down by linear interpolation in each of its tetrahedra.
//!
//! Why: the harmonic extension of the boundary motion folds over a region of the solid of a
//! fixed size, whatever the mesh (nefertiti, 0.40-0.43 % of the elements inverted after the
//! relocation at uniform levels 15, 16 and 19), and SUS moves one node at a time by a fraction
//! of its element size, so the sweeps it needs grow as 1/h: 50, 73 and ~280 sweeps at levels
//! 15, 16 and 19, past the sweep cap at level 20. The coarser mesh has the same fold in fewer
//! elements, which SUS undoes in proportionally fewer sweeps. Each fine tetrahedron lies in one
//! coarse tetrahedron of the forest, and a linear map of a positive tetrahedron keeps every
//! tetrahedron inside it positive, so the interpolated mesh is valid; what is left to the
//! relocation is the gap between the coarse boundary's chords and the fine boundary nodes on
//! the surface, a layer a few coarse elements thick.

use super::length_error::ErrorIndex;
use super::pipeline::{map_and_untangle_mesh, MeshOptions, SlideGuard, StageTimes};
use crate::bisection::Forest;
use crate::error::Result;
use crate::geometry::{cross, dot, sub, Point3};
use crate::param::boundary_map::BoundaryMap;
use rayon::prelude::*;

/// Bisections between a mesh and the coarser one its inner nodes start from (3: h halves).
pub const COARSE_STEP: u32 = 3;

/// Inner nodes' start positions in the solid for the mesh `tets` on the unit-cube nodes `unit`
/// (`leaf_of_tet` its tetrahedra's forest leaves, all below the uniform refinement to `level`),
/// or None when the mesh is not fine enough for it (`opts.coarse_start_from`) or the coarser
/// mesh could not be untangled (then the relocation starts from the cube, as on small meshes).
/// The coarser mesh is itself placed this way when it is fine enough.
#[allow(clippy::too_many_arguments)]
pub fn coarse_start(
    map: &dyn BoundaryMap,
    forest: &Forest,
    leaf_of_tet: &[u32],
    unit: &[Point3],
    tets: &[[u32; 4]],
    level: u32,
    opts: &MeshOptions,
    guard: SlideGuard,
    index: &ErrorIndex,
    bound: Option<f64>,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<Option<Vec<Point3>>> {
    if level < opts.coarse_start_from.max(COARSE_STEP) {
        return Ok(None);
    }
    let coarse_level = level - COARSE_STEP;
    let Some((ids, points, coarse_tets)) = level_mesh(forest, coarse_level) else {
        return Ok(None);
    };
    let cube_points = points.clone();
    // Only the untangling matters here: SUS stops at its first smoothing sweep once valid.
    let coarse_opts = MeshOptions { sus: crate::sus::sweep::SusOptions { tolerance: f64::INFINITY, ..opts.sus }, polish_sweeps: 0, ..*opts };
    let coarse = map_and_untangle_mesh(map, forest, points, coarse_tets, ids.clone(), coarse_level, &coarse_opts, guard, index, bound, &mut StageTimes::default(), progress)?;
    // Chord splits would put nodes inside the coarse elements: their corners alone would not
    // give a valid interpolation.
    if !coarse.outcome.valid() || coarse.chord_splits > 0 {
        return Ok(None);
    }
    let solid = &coarse.outcome.points;
    // Each node is interpolated in the coarse ancestor of the first tetrahedron that has it.
    let mut first = vec![u32::MAX; unit.len()];
    for (t, tet) in tets.iter().enumerate() {
        for &v in tet {
            if first[v as usize] == u32::MAX {
                first[v as usize] = t as u32;
            }
        }
    }
    let start = (0..unit.len())
        .into_par_iter()
        .map(|v| {
            let mut e = leaf_of_tet[first[v] as usize];
            while forest.level(e) as u32 > coarse_level {
                e = forest.parent(e).expect("a leaf below the uniform level has an ancestor at it");
            }
            let k = ids.binary_search(&e).expect("the ancestor is a coarse element");
            let c = coarse.tets[k];
            let b = barycentric(c.map(|i| cube_points[i as usize]), unit[v]);
            let mut x = [0.0; 3];
            for (i, &w) in c.iter().zip(&b) {
                let p = solid[*i as usize];
                (0..3).for_each(|d| x[d] += w * p[d]);
            }
            x
        })
        .collect();
    Ok(Some(start))
}

/// The mesh of the forest's elements at `level` (all of them refined at least that far):
/// their ids (increasing), unit-cube nodes and positively oriented tetrahedra; None if a leaf
/// is coarser.
fn level_mesh(forest: &Forest, level: u32) -> Option<(Vec<u32>, Vec<Point3>, Vec<[u32; 4]>)> {
    let mut ids = Vec::new();
    let mut stack: Vec<u32> = (0..forest.n_macro_elements() as u32).collect();
    while let Some(e) = stack.pop() {
        if forest.level(e) as u32 == level {
            ids.push(e);
        } else {
            stack.extend(forest.children(e)?);
        }
    }
    ids.sort_unstable();
    let corners: Vec<[u32; 4]> = ids.par_iter().map(|&e| forest.oriented_vertices(e)).collect();
    let mut nodes: Vec<u32> = corners.iter().flatten().copied().collect();
    nodes.par_sort_unstable();
    nodes.dedup();
    let tets = corners.par_iter().map(|c| c.map(|n| nodes.binary_search(&n).expect("a corner") as u32)).collect();
    let points = nodes.par_iter().map(|&n| forest.node_coords(n)).collect();
    Some((ids, points, tets))
}

/// Barycentric coordinates of p in the tetrahedron c.
fn barycentric(c: [Point3; 4], p: Point3) -> [f64; 4] {
    let vol = |a: Point3, b: Point3, cc: Point3, d: Point3| dot(sub(b, a), cross(sub(cc, a), sub(d, a)));
    let total = vol(c[0], c[1], c[2], c[3]);
    let b1 = vol(c[0], p, c[2], c[3]) / total;
    let b2 = vol(c[0], c[1], p, c[3]) / total;
    let b3 = vol(c[0], c[1], c[2], p) / total;
    [1.0 - b1 - b2 - b3, b1, b2, b3]
}
