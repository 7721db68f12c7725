//! The intake pipeline: validate, clean, analyse, optionally fill holes and analyse again.
//! This module only wires the stages and turns their findings into [`Defect`]s.

use super::clean::clean;
use super::fill_holes::fill_holes;
use super::intersect::self_intersections;
use super::report::{fmt_point, BoundaryLoop, Defect, DefectKind, IndexSpace, SurfaceReport};
use super::topology::{boundary_loops, components, genus, non_manifold_vertices, orient, Edges};
use super::{validate, SurfaceMesh};
use crate::geometry::{norm, sub, Point3};

/// Options of [`intake`].
#[derive(Debug, Clone, PartialEq)]
pub struct IntakeOptions {
    /// Vertices closer than this times the bounding-box diagonal are merged.
    pub merge_tolerance: f64,
    /// Run the self-intersection test (the most expensive check).
    pub self_intersections: bool,
    /// Close every boundary loop with a refined, faired patch (an explicit repair).
    pub fill_holes: bool,
}

impl Default for IntakeOptions {
    fn default() -> Self {
        IntakeOptions { merge_tolerance: 1e-7, self_intersections: true, fill_holes: false }
    }
}

/// Result of [`intake`]: the cleaned, oriented surface (empty after a fatal defect), the map back
/// to the input numbering, and the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Intake {
    pub surface: SurfaceMesh,
    /// #V of `surface`: input index of each vertex; u32::MAX for vertices made by hole filling.
    pub input_vertex: Vec<u32>,
    pub report: SurfaceReport,
}

/// Runs surface intake on V (#V by 3) and F (#F by 3, 0-based indices, any sign so that bad
/// input can be reported rather than rejected by the type). Never panics; every problem is a
/// defect in the report. Indices in the report are input indices, or (after hole filling)
/// indices of the returned surface.
pub fn intake(v: &[Point3], f: &[[i64; 3]], opts: &IntakeOptions) -> Intake {
    let mut report = SurfaceReport::new(IndexSpace::Input, v.len(), f.len());
    let fatal = |mut report: SurfaceReport, d: Defect| {
        report.defects.push(d);
        Intake { surface: SurfaceMesh::default(), input_vertex: vec![], report }
    };
    if let Some(d) = validate::empty(v.len(), f.len()) {
        return fatal(report, d);
    }
    let f = match validate::faces_in_range(f, v.len()) {
        Ok(f) => f,
        Err(d) => return fatal(report, d),
    };
    if let Some(d) = validate::non_finite(v) {
        return fatal(report, d);
    }
    let c = clean(v, &f, opts.merge_tolerance);
    report.cleaning = c.cleaning.clone();
    let first = analyze(c.v, c.f, &c.input_vertex, &c.input_face, opts, &mut report);
    if !opts.fill_holes || first.loops.is_empty() {
        return Intake { surface: first.surface, input_vertex: c.input_vertex, report };
    }
    let refuse = |mut report: SurfaceReport, surface: SurfaceMesh, why: String| {
        report.defects.push(Defect {
            kind: DefectKind::RepairFailed,
            message: format!("holes not filled: {why}"),
            vertices: vec![],
            faces: vec![],
            positions: vec![],
        });
        Intake { surface, input_vertex: c.input_vertex.clone(), report }
    };
    if report.non_manifold_edges + report.non_manifold_vertices > 0 || !report.orientable {
        return refuse(report, first.surface, "the surface must be manifold and orientable first".into());
    }
    match fill_holes(&first.surface, &first.loops) {
        Err(e) => refuse(report, first.surface, e.to_string()),
        Ok((filled, holes)) => {
            let mut again = SurfaceReport::new(IndexSpace::Output, v.len(), f.len());
            again.cleaning = report.cleaning.clone();
            let identity_v: Vec<u32> = (0..filled.v.len() as u32).collect();
            let identity_f: Vec<u32> = (0..filled.f.len() as u32).collect();
            let second = analyze(filled.v, filled.f, &identity_v, &identity_f, opts, &mut again);
            again.filled_holes = holes;
            let mut input_vertex = c.input_vertex.clone();
            input_vertex.resize(second.surface.v.len(), u32::MAX);
            Intake { surface: second.surface, input_vertex, report: again }
        }
    }
}

struct Analysis {
    /// Oriented surface.
    surface: SurfaceMesh,
    /// Boundary loops in surface indices, walked in the direction of their faces.
    loops: Vec<Vec<u32>>,
}

/// Topology, orientation, genus and self-intersections of a cleaned surface; findings go into
/// `report`, with vertex i named `vmap[i]` and face t named `fmap[t]`.
fn analyze(
    v: Vec<Point3>,
    f: Vec<[u32; 3]>,
    vmap: &[u32],
    fmap: &[u32],
    opts: &IntakeOptions,
    report: &mut SurfaceReport,
) -> Analysis {
    let d = &mut report.defects;
    let pos = |i: u32| v[i as usize];
    let name_v = |i: u32| vmap[i as usize];
    report.vertices = v.len();
    report.faces = f.len();

    let degenerate = validate::degenerate_faces(&v, &f);
    for &t in &degenerate {
        let [a, b, c] = f[t as usize];
        d.push(Defect {
            kind: DefectKind::Degenerate,
            message: format!(
                "triangle {} has zero area: vertices {}, {}, {} at {}, {}, {} are collinear",
                fmap[t as usize],
                name_v(a),
                name_v(b),
                name_v(c),
                fmt_point(pos(a)),
                fmt_point(pos(b)),
                fmt_point(pos(c))
            ),
            vertices: vec![name_v(a), name_v(b), name_v(c)],
            faces: vec![fmap[t as usize]],
            positions: vec![pos(a), pos(b), pos(c)],
        });
    }

    let edges = Edges::new(&f);
    report.edges = edges.len();
    let nm_edges = edges.non_manifold();
    report.non_manifold_edges = nm_edges.len();
    for &e in &nm_edges {
        let [a, b] = edges.edges[e as usize];
        let faces: Vec<u32> = edges.faces_of(e as usize).iter().map(|&t| fmap[t as usize]).collect();
        d.push(Defect {
            kind: DefectKind::NonManifoldEdge,
            message: format!(
                "edge ({}, {}) from {} to {} is shared by {} triangles ({}); at most 2 may share an edge",
                name_v(a),
                name_v(b),
                fmt_point(pos(a)),
                fmt_point(pos(b)),
                faces.len(),
                join(&faces)
            ),
            vertices: vec![name_v(a), name_v(b)],
            faces,
            positions: vec![pos(a), pos(b)],
        });
    }
    let nm_vertices = non_manifold_vertices(v.len(), &f);
    report.non_manifold_vertices = nm_vertices.len();
    for &(i, fans) in &nm_vertices {
        d.push(Defect {
            kind: DefectKind::NonManifoldVertex,
            message: format!(
                "vertex {} at {} is non-manifold: its triangles form {fans} separate fans (the surface pinches there)",
                name_v(i),
                fmt_point(pos(i))
            ),
            vertices: vec![name_v(i)],
            faces: vec![],
            positions: vec![pos(i)],
        });
    }

    let o = orient(&v, &f, &edges);
    report.flipped_faces = o.flipped;
    report.orientable = o.conflicts.is_empty();
    for &(_, e) in &o.conflicts {
        let [a, b] = edges.edges[e as usize];
        let faces: Vec<u32> = edges.faces_of(e as usize).iter().map(|&t| fmap[t as usize]).collect();
        d.push(Defect {
            kind: DefectKind::NonOrientable,
            message: format!(
                "the surface is not orientable (like a Moebius strip): no choice of triangle orientations agrees \
                 across edge ({}, {}) from {} to {} (triangles {})",
                name_v(a),
                name_v(b),
                fmt_point(pos(a)),
                fmt_point(pos(b)),
                join(&faces)
            ),
            vertices: vec![name_v(a), name_v(b)],
            faces,
            positions: vec![pos(a), pos(b)],
        });
    }
    let f = o.f;
    // Face edge ids follow vertex order, which orientation changed.
    let edges = Edges::new(&f);

    let loops = boundary_loops(&f, &edges);
    report.boundary_edges = edges.boundary().len();
    for l in &loops {
        let perimeter: f64 = (0..l.len()).map(|k| norm(sub(pos(l[k]), pos(l[(k + 1) % l.len()])))).sum();
        let named: Vec<u32> = l.iter().map(|&i| name_v(i)).collect();
        d.push(Defect {
            kind: DefectKind::Boundary,
            message: format!(
                "open boundary: a hole bounded by {} edges (perimeter {:.6}) through vertex {} at {}",
                l.len(),
                perimeter,
                named[0],
                fmt_point(pos(l[0]))
            ),
            vertices: named.clone(),
            faces: vec![],
            positions: l.iter().map(|&i| pos(i)).collect(),
        });
        report.boundary_loops.push(BoundaryLoop { vertices: named, perimeter });
    }

    let (face_comp, n_comp) = components(v.len(), &f);
    report.components = n_comp;
    report.euler_characteristic = v.len() as i64 - edges.len() as i64 + f.len() as i64;
    // Per component: chi and boundary loops, for the genus.
    let mut comp_of_vertex = vec![0u32; v.len()];
    let mut chi = vec![0i64; n_comp];
    let mut faces_in = vec![0usize; n_comp];
    let mut first_vertex = vec![u32::MAX; n_comp];
    for (t, tri) in f.iter().enumerate() {
        let c = face_comp[t];
        chi[c as usize] += 1;
        faces_in[c as usize] += 1;
        for &i in tri {
            comp_of_vertex[i as usize] = c;
        }
        if first_vertex[c as usize] == u32::MAX {
            first_vertex[c as usize] = tri[0];
        }
    }
    for &c in &comp_of_vertex {
        chi[c as usize] += 1;
    }
    for e in &edges.edges {
        chi[comp_of_vertex[e[0] as usize] as usize] -= 1;
    }
    let mut loops_in = vec![0usize; n_comp];
    for l in &loops {
        loops_in[comp_of_vertex[l[0] as usize] as usize] += 1;
    }
    report.genus = if nm_edges.is_empty() && nm_vertices.is_empty() && report.orientable {
        (0..n_comp).map(|c| genus(chi[c], loops_in[c])).sum::<Option<u64>>()
    } else {
        None
    };
    if n_comp > 1 {
        let sizes: Vec<String> = faces_in.iter().map(|n| n.to_string()).collect();
        let firsts: Vec<u32> = first_vertex.iter().map(|&i| name_v(i)).collect();
        d.push(Defect {
            kind: DefectKind::Components,
            message: format!(
                "{n_comp} separate connected pieces (with {} triangles; first vertices {}); one solid is needed",
                sizes.join(", "),
                join(&firsts)
            ),
            vertices: firsts,
            faces: vec![],
            positions: first_vertex.iter().map(|&i| pos(i)).collect(),
        });
    }
    let surface = SurfaceMesh { v, f };
    report.signed_volume = surface.signed_volume();
    if opts.self_intersections {
        let mut skip = vec![false; surface.f.len()];
        for &t in &degenerate {
            skip[t as usize] = true;
        }
        let pairs = self_intersections(&surface.v, &surface.f, &skip);
        report.self_intersections = Some(pairs.len());
        for [i, j] in pairs {
            let corners: Vec<u32> = surface.f[i as usize].iter().chain(surface.f[j as usize].iter()).copied().collect();
            let c = centroid(&surface, i);
            report.defects.push(Defect {
                kind: DefectKind::SelfIntersection,
                message: format!("triangles {} and {} intersect near {}", fmap[i as usize], fmap[j as usize], fmt_point(c)),
                vertices: corners.iter().map(|&k| vmap[k as usize]).collect(),
                faces: vec![fmap[i as usize], fmap[j as usize]],
                positions: corners.iter().map(|&k| surface.v[k as usize]).collect(),
            });
        }
    }
    Analysis { surface, loops }
}

fn centroid(s: &SurfaceMesh, t: u32) -> Point3 {
    let [a, b, c] = s.corners(t as usize);
    [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0)
}

fn join(x: &[u32]) -> String {
    x.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::topology::tests::{moebius_strip, octahedron, torus};

    fn run(v: &[Point3], f: &[[u32; 3]]) -> Intake {
        let fi: Vec<[i64; 3]> = f.iter().map(|t| t.map(|k| k as i64)).collect();
        intake(v, &fi, &IntakeOptions::default())
    }

    fn kinds(r: &SurfaceReport) -> Vec<DefectKind> {
        let mut k: Vec<DefectKind> = r.defects.iter().map(|d| d.kind).collect();
        k.dedup();
        k
    }

    #[test]
    fn valid_octahedron_passes_and_is_oriented_outward() {
        let (v, f) = octahedron();
        let inv: Vec<[u32; 3]> = f.iter().map(|t| [t[0], t[2], t[1]]).collect();
        let r = run(&v, &inv);
        assert!(r.report.is_valid(), "{:?}", r.report.defects);
        assert_eq!(r.report.genus, Some(0));
        assert_eq!(r.report.euler_characteristic, 2);
        assert_eq!(r.report.flipped_faces, 8);
        assert!(r.report.signed_volume > 0.0);
        assert_eq!(r.report.self_intersections, Some(0));
    }

    #[test]
    fn each_fatal_defect_is_reported_alone() {
        let (v, f) = octahedron();
        assert_eq!(kinds(&run(&[], &[]).report), vec![DefectKind::Empty]);
        let mut bad = v.clone();
        bad[3][1] = f64::NAN;
        assert_eq!(kinds(&run(&bad, &f).report), vec![DefectKind::NonFinite]);
        let fi = vec![[0i64, 1, 7]];
        assert_eq!(kinds(&intake(&v, &fi, &IntakeOptions::default()).report), vec![DefectKind::IndexOutOfRange]);
    }

    #[test]
    fn torus_is_reported_as_genus_one() {
        let (v, f) = torus(10, 7);
        let r = run(&v, &f).report;
        // Genus > 0 is no defect: a polycube meccano meshes it.
        assert_eq!(r.genus, Some(1));
        assert!(r.is_valid(), "{:?}", r.defects);
    }

    #[test]
    fn holes_and_components_are_reported() {
        let (v, f) = octahedron();
        let mut v2 = v.clone();
        v2.extend(v.iter().map(|p| [p[0] + 5.0, p[1], p[2]]));
        let mut f2: Vec<[u32; 3]> = f[1..].to_vec();
        f2.extend(f.iter().map(|t| t.map(|i| i + 6)));
        let r = run(&v2, &f2).report;
        assert_eq!(r.components, 2);
        assert_eq!(r.boundary_loops.len(), 1);
        assert_eq!(r.boundary_edges, 3);
        assert_eq!(r.genus, Some(0));
        assert!(r.count(DefectKind::Boundary) == 1 && r.count(DefectKind::Components) == 1);
    }

    #[test]
    fn degenerate_triangle_is_named_with_input_indices() {
        // An octahedron whose equator vertex 0 is split by a stray collinear triangle.
        let (mut v, mut f) = octahedron();
        v.push([3.0, 0.0, 0.0]);
        v.push([2.0, 0.0, 0.0]);
        f.push([0, 6, 7]);
        let r = run(&v, &f).report;
        let d = r.defects.iter().find(|d| d.kind == DefectKind::Degenerate).unwrap();
        assert_eq!(d.faces, vec![8]);
        assert_eq!(d.vertices, vec![0, 6, 7]);
    }

    #[test]
    fn non_manifold_vertex_is_named_with_its_position() {
        let (v, f) = octahedron();
        let mut v2 = v.clone();
        v2.extend(v.iter().map(|p| [p[0] + 2.0, p[1], p[2]]));
        let f2: Vec<[u32; 3]> = f.iter().copied().chain(f.iter().map(|t| t.map(|i| i + 6))).collect();
        // Vertex 7 of the copy sits exactly on vertex 0: merging makes the pinch.
        let r = run(&v2, &f2).report;
        assert_eq!(r.cleaning.merged_vertices, 1);
        let d = r.defects.iter().find(|d| d.kind == DefectKind::NonManifoldVertex).unwrap();
        assert_eq!(d.vertices, vec![0]);
        assert_eq!(d.positions, vec![[1.0, 0.0, 0.0]]);
        assert_eq!(r.genus, None);
    }

    #[test]
    fn interpenetrating_octahedra_self_intersect() {
        let (v, f) = octahedron();
        let mut v2 = v.clone();
        v2.extend(v.iter().map(|p| [p[0] + 0.5, p[1] + 0.1, p[2] + 0.2]));
        let f2: Vec<[u32; 3]> = f.iter().copied().chain(f.iter().map(|t| t.map(|i| i + 6))).collect();
        let r = run(&v2, &f2).report;
        assert!(r.self_intersections.unwrap() > 0);
        let d = r.defects.iter().find(|d| d.kind == DefectKind::SelfIntersection).unwrap();
        assert!(d.faces[0] < 8 && d.faces[1] >= 8);
    }

    #[test]
    fn non_manifold_edge_and_non_orientable_are_reported_and_block_hole_filling() {
        let (mut v, mut f) = octahedron();
        v.push([0.5, 0.5, 2.0]);
        f.push([0, 2, 6]); // a fin on edge (0, 2)
        let fi: Vec<[i64; 3]> = f.iter().map(|t| t.map(|k| k as i64)).collect();
        let opts = IntakeOptions { fill_holes: true, ..IntakeOptions::default() };
        let r = intake(&v, &fi, &opts).report;
        let d = r.defects.iter().find(|d| d.kind == DefectKind::NonManifoldEdge).unwrap();
        assert_eq!((d.vertices.clone(), d.faces.len()), (vec![0, 2], 3));
        assert_eq!(r.count(DefectKind::RepairFailed), 1);
        assert_eq!(r.genus, None);

        // A Moebius strip: non-orientable, one boundary, genus undefined.
        let n = 8;
        let (v, f) = moebius_strip(n);
        let r = run(&v, &f).report;
        assert!(!r.orientable);
        assert_eq!(r.count(DefectKind::NonOrientable), 1);
        assert_eq!(r.boundary_edges, 2 * n);
        assert_eq!(r.genus, None);
    }

    #[test]
    fn filled_surface_reports_refer_to_the_output_numbering() {
        let (v, f) = octahedron();
        let fi: Vec<[i64; 3]> = f[1..].iter().map(|t| t.map(|k| k as i64)).collect();
        let out = intake(&v, &fi, &IntakeOptions { fill_holes: true, ..IntakeOptions::default() });
        assert!(out.report.is_valid(), "{:?}", out.report.defects);
        assert_eq!(out.report.indices, IndexSpace::Output);
        assert_eq!(out.surface.f.len(), 8);
        assert_eq!(out.input_vertex, vec![0, 1, 2, 3, 4, 5]);
    }

}
