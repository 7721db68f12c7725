//! The volume parameterization: the meccano mesh whose boundary nodes sit where SUS slid them
//! in their cube faces, with its inner nodes moved until every parametric tetrahedron is
//! positive again, so the piecewise-linear map from the cube to the solid is one-to-one.
//!
//! SUS only keeps each cube face's triangulation valid while boundary nodes slide (guarding
//! the parametric tetrahedra as well pinned every boundary node inside its first star, which
//! cost nefertiti 0.02 of mean q1 and 3 points of elements below q1 0.3). A slide can then
//! push a face node past the inner meccano node above it; the cube is convex and its boundary
//! triangulation valid, so untangling the inner nodes with the boundary held repairs that in
//! every case seen but one (slides next to a cube corner, nefertiti at 200k elements with a
//! wider rescue), for which the pipeline slides again with every parametric element guarded.

use crate::error::{MeccanoError, Result};
use crate::geometry::quality::mesh_quality;
use crate::geometry::Point3;
use crate::sus::sweep::{untangle_and_smooth, BoundaryMode, SusOptions};

/// Inputs: the user-cube positions of all nodes (boundary nodes on the cube's faces) and the
/// tetrahedra (#T by 4, positively oriented in the solid). Output: the same positions with the
/// inner nodes moved as little as untangling needs (unchanged if no tetrahedron is inverted),
/// checked exactly in these coordinates. Error: inner nodes that cannot untangle the cube.
pub fn untangle_parametric(parametric: Vec<Point3>, tets: &[[u32; 4]]) -> Result<Vec<Point3>> {
    let (_, inverted) = mesh_quality(&parametric, tets);
    if !inverted.iter().any(|&b| b) {
        return Ok(parametric);
    }
    // Stop on the first sweep that finds the mesh valid: the parameterization need not be
    // smoothed, only one-to-one, and inner nodes far from the slides keep their place.
    let opts = SusOptions { tolerance: f64::INFINITY, max_sweeps: 200, stall_sweeps: 40, ..SusOptions::default() };
    let out = untangle_and_smooth(&parametric, tets, &[], BoundaryMode::Fixed, &opts)?;
    // The sweep log counts inverted elements over the whole mesh by the exact predicate.
    let left = out.log.last().map_or(0, |r| r.inverted);
    if left > 0 {
        return Err(MeccanoError::UntanglingFailed {
            inverted: left,
            tets: tets.len(),
            why: format!("of the parametric mesh in the cube, after {} sweeps ({:?})", out.log.len() - 1, out.stop),
        });
    }
    Ok(out.points)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bisection::Polycube;
    use crate::geometry::tet_mesh::boundary_faces;

    #[test]
    fn inner_nodes_that_invert_the_parametric_mesh_are_moved_and_valid_meshes_are_kept() {
        let mut forest = Polycube::new(&[[0, 0, 0]]).unwrap().forest();
        let all = forest.leaves();
        forest.refine_times(&all, 9, &mut ()).unwrap();
        let mesh = forest.leaf_mesh();
        let (pts, tets) = (mesh.points, mesh.tets);
        assert_eq!(untangle_parametric(pts.clone(), &tets).unwrap(), pts);
        // What a slide of the face nodes below does, seen from the inner nodes: the first
        // inner layer over part of the z = 0 face ends up past the face.
        let inverted = |p: &[Point3]| mesh_quality(p, &tets).1.iter().filter(|&&b| b).count();
        let mut moved = pts.clone();
        for q in moved.iter_mut().filter(|q| q[2] == 0.125 && q[0] > 0.3 && q[0] < 0.7 && q[1] > 0.3 && q[1] < 0.7) {
            q[2] = -0.02;
            q[0] += 0.05;
        }
        assert!(inverted(&moved) > 0);
        let fixed = untangle_parametric(moved.clone(), &tets).unwrap();
        assert_eq!(inverted(&fixed), 0);
        // Boundary nodes keep their bits; every node ends inside the cube.
        let mut on = vec![false; pts.len()];
        boundary_faces(&tets).iter().flatten().for_each(|&w| on[w as usize] = true);
        assert!((0..pts.len()).filter(|&w| on[w]).all(|w| fixed[w] == pts[w]));
        assert!(fixed.iter().flatten().all(|&c| (0.0..=1.0).contains(&c)));
    }
}
