//! Wavefront OBJ reader for surfaces: `v` and `f` records only.
//!
//! Written here rather than taken from meshio or tobj because we need three things they do not
//! give together: the file's own vertex numbering kept (so reports name vertices a user can find),
//! f64 coordinates, and `f a/b/c` faces whose texture indices outnumber the vertices (UV seams,
//! e.g. spot.obj, on which meshio 5.3 fails). Every malformed record is a typed error naming the
//! line; nothing here panics on any byte sequence.

use super::polygons::{split_quads, POLYGON_MESSAGE};
use super::RawSurface;
use crate::error::{MeccanoError, Result};
use crate::geometry::Point3;


/// Parses OBJ text. `path` is only used in error messages.
/// Faces: `f i j k [l]` with each corner `i`, `i/t`, `i//n` or `i/t/n`; negative indices count
/// back from the last vertex read. Faces with more than four corners are rejected (name the line):
/// triangulate them in a modeller. Free-form geometry (`curv`, `surf`) is rejected, other records
/// (`vt`, `vn`, `g`, `o`, `s`, `usemtl`, `mtllib`, `l`, `p`) are ignored.
pub fn parse_obj(bytes: &[u8], path: &str) -> Result<RawSurface> {
    let err = |line: usize, message: String| MeccanoError::Parse { path: path.to_string(), line, message };
    let mut v: Vec<Point3> = Vec::new();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut quads: Vec<[u32; 4]> = Vec::new();
    // Face corners as 1-based file indices, checked once all vertices are known (a file may list
    // faces before vertices); remember the line of the first use of each too-large index.
    let mut max_index: (u64, usize) = (0, 0);
    for (lineno, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = lineno + 1;
        let mut tokens = raw.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty());
        let Some(key) = tokens.next() else { continue };
        match key {
            b"v" => {
                let mut p = [0.0; 3];
                for (k, c) in p.iter_mut().enumerate() {
                    let t = tokens.next().ok_or_else(|| err(line, format!("vertex has {k} coordinates, expected 3")))?;
                    *c = parse_f64(t).ok_or_else(|| err(line, format!("vertex coordinate {:?} is not a number", lossy(t))))?;
                }
                if v.len() >= u32::MAX as usize - 1 {
                    return Err(err(line, "more than 2^32 - 2 vertices".into()));
                }
                v.push(p);
            }
            b"f" => {
                let mut corners = [0u32; 4];
                let mut n = 0usize;
                for t in tokens {
                    let idx_tok = t.split(|&b| b == b'/').next().unwrap_or(t);
                    let i = parse_i64(idx_tok)
                        .ok_or_else(|| err(line, format!("face corner {:?} is not a vertex index", lossy(t))))?;
                    let resolved: i64 = if i > 0 {
                        i - 1
                    } else if i < 0 {
                        v.len() as i64 + i
                    } else {
                        return Err(err(line, "face refers to vertex 0; OBJ indices start at 1".into()));
                    };
                    if resolved < 0 {
                        return Err(err(line, format!("face corner {i} refers before the first vertex ({} read so far)", v.len())));
                    }
                    if resolved >= u32::MAX as i64 {
                        return Err(err(line, format!("face corner {i} is out of range")));
                    }
                    if resolved as u64 + 1 > max_index.0 {
                        max_index = (resolved as u64 + 1, line);
                    }
                    if n == 4 {
                        return Err(err(line, POLYGON_MESSAGE.into()));
                    }
                    corners[n] = resolved as u32;
                    n += 1;
                }
                match n {
                    3 => tris.push([corners[0], corners[1], corners[2]]),
                    4 => quads.push(corners),
                    _ => return Err(err(line, format!("face has {n} corners, expected 3 or 4"))),
                }
            }
            b"curv" | b"curv2" | b"surf" | b"cstype" => {
                return Err(err(line, "free-form geometry (curves/surfaces) is not supported; export a triangle mesh".into()));
            }
            _ => {}
        }
    }
    if max_index.0 > v.len() as u64 {
        return Err(err(max_index.1, format!("face refers to vertex {}, but the file has only {} vertices", max_index.0, v.len())));
    }
    let quads_split = quads.len();
    if !quads.is_empty() {
        // Keep the file's face order where it matters least: triangles first, then split quads.
        tris.extend(split_quads(&v, &quads));
    }
    Ok(RawSurface { v, f: tris, quads_split })
}

/// Reads and parses an OBJ file; the file is only read.
pub fn read_obj(path: &std::path::Path) -> Result<RawSurface> {
    let bytes = std::fs::read(path)
        .map_err(|e| MeccanoError::InvalidInput(format!("{}: cannot read ({e})", path.display())))?;
    parse_obj(&bytes, &path.display().to_string())
}

fn parse_f64(t: &[u8]) -> Option<f64> {
    std::str::from_utf8(t).ok()?.parse::<f64>().ok()
}

fn parse_i64(t: &[u8]) -> Option<i64> {
    std::str::from_utf8(t).ok()?.parse::<i64>().ok()
}

fn lossy(t: &[u8]) -> String {
    let s = String::from_utf8_lossy(t);
    s.chars().take(40).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::tests::assert_errors_name_lines;

    #[test]
    fn reads_vertices_faces_texture_corners_and_negative_indices() {
        let text = b"# a tetrahedron\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nvt 0.5 0.5\n\
f 1/1 3/2 2/3\nf 1//1 2//1 4//1\nf -4/1/1 -1/2/2 -2/5/5\nf 2 3 4\n";
        let s = parse_obj(text, "t.obj").unwrap();
        assert_eq!(s.v.len(), 4);
        assert_eq!(s.f, vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]);
    }

    #[test]
    fn quads_are_split_and_polygons_rejected() {
        let s = parse_obj(b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", "q.obj").unwrap();
        assert_eq!((s.f.len(), s.quads_split), (2, 1));
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 2 0\nf 1 2 3 4 5\n", "p.obj").unwrap_err();
        assert!(matches!(e, MeccanoError::Parse { line: 6, .. }), "{e}");
    }

    #[test]
    fn malformed_records_name_their_line() {
        assert_errors_name_lines(parse_obj, &[
            (&b"v 0 0\n"[..], 1),
            (b"v 0 0 0\nv 1 x 0\n", 2),
            (b"v 0 0 0\nf 1 1\n", 2),
            (b"v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 9\n", 5),
            (b"v 0 0 0\nf 0 1 1\n", 2),
            (b"v 0 0 0\nf -2 1 1\n", 2),
            (b"f 1 2 a\n", 1),
        ]);
    }

    #[test]
    fn non_finite_coordinates_are_read_for_validation_to_report() {
        let s = parse_obj(b"v nan 0 0\nv inf 0 0\n", "n.obj").unwrap();
        assert!(s.v[0][0].is_nan() && s.v[1][0].is_infinite());
    }

    proptest::proptest! {
        #[test]
        fn never_panics_on_obj_like_text(lines in proptest::collection::vec("(v|f|vt|#)( -?[0-9]{1,3}(/[0-9]?)?){0,5}", 0..30)) {
            let _ = parse_obj(lines.join("\n").as_bytes(), "fuzz.obj");
        }
    }
}
