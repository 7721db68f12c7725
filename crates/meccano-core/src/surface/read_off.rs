//! OFF reader (Geomview Object File Format, ASCII): header `OFF` (also `COFF`, `NOFF`, `CNOFF`,
//! `STOFF`, ...: the extra per-vertex values are skipped), counts, one vertex per line, one face
//! `n i_1 .. i_n [colour]` per line; `#` starts a comment.
//!
//! Our own rather than meshio's because meshio 5.3 reads triangle-only OFF files and splits the
//! count line on single spaces; here quads are split like OBJ quads, larger polygons and binary
//! OFF are rejected naming the line, and nothing panics on any byte sequence.

use super::polygons::{split_quads, POLYGON_MESSAGE};
use super::RawSurface;
use crate::error::{MeccanoError, Result};
use crate::geometry::Point3;

/// Parses OFF text. `path` is only used in error messages. Output as for OBJ: V in file order,
/// triangles then split quads.
pub fn parse_off(bytes: &[u8], path: &str) -> Result<RawSurface> {
    let err = |line: usize, message: String| MeccanoError::Parse { path: path.to_string(), line, message };
    let last_line = bytes.split(|&b| b == b'\n').count();
    // Significant lines: comments stripped, blank lines skipped, with their 1-based numbers.
    let mut lines = bytes.split(|&b| b == b'\n').enumerate().filter_map(|(i, raw)| {
        let raw = raw.split(|&b| b == b'#').next().unwrap_or(raw);
        let toks: Vec<&[u8]> = raw.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty()).collect();
        (!toks.is_empty()).then_some((i + 1, toks))
    });
    let (hline, mut header) = lines.next().ok_or_else(|| err(1, "empty file; expected an OFF header".into()))?;
    let key = header.remove(0);
    let is_off = key.ends_with(b"OFF") && key.iter().all(|b| b.is_ascii_alphabetic());
    if !is_off || key.contains(&b'n') {
        return Err(err(hline, format!("expected the header OFF, got {:?}", String::from_utf8_lossy(key))));
    }
    if header.first().is_some_and(|t| t.eq_ignore_ascii_case(b"BINARY")) {
        return Err(err(hline, "binary OFF is not supported; write it as ASCII OFF".into()));
    }
    // Counts may follow the keyword on the same line.
    let (cline, counts) = if header.is_empty() {
        lines.next().ok_or_else(|| err(hline + 1, "missing the counts line (vertices faces edges)".into()))?
    } else {
        (hline, header)
    };
    let count = |k: usize| -> Result<usize> {
        let t = counts.get(k).ok_or_else(|| err(cline, "the counts line needs the numbers of vertices and faces".into()))?;
        parse::<usize>(t).ok_or_else(|| err(cline, format!("count {:?} is not a non-negative integer", String::from_utf8_lossy(t))))
    };
    let (nv, nf) = (count(0)?, count(1)?);
    if nv >= u32::MAX as usize {
        return Err(err(cline, format!("{nv} vertices is more than this reader supports")));
    }
    let mut v: Vec<Point3> = Vec::with_capacity(nv.min(1 << 24));
    for k in 0..nv {
        let (line, toks) = lines.next().ok_or_else(|| err(last_line, format!("the file ends after {k} of {nv} vertices")))?;
        if toks.len() < 3 {
            return Err(err(line, format!("vertex has {} coordinates, expected 3", toks.len())));
        }
        let mut p = [0.0; 3];
        for (c, t) in p.iter_mut().zip(&toks) {
            *c = parse::<f64>(t).ok_or_else(|| err(line, format!("vertex coordinate {:?} is not a number", String::from_utf8_lossy(t))))?;
        }
        v.push(p);
    }
    let mut tris: Vec<[u32; 3]> = Vec::with_capacity(nf.min(1 << 24));
    let mut quads: Vec<[u32; 4]> = Vec::new();
    for k in 0..nf {
        let (line, toks) = lines.next().ok_or_else(|| err(last_line, format!("the file ends after {k} of {nf} faces")))?;
        let n = parse::<usize>(toks[0]).ok_or_else(|| err(line, "a face must start with its number of corners".into()))?;
        if !(3..=4).contains(&n) {
            return Err(err(line, if n > 4 { POLYGON_MESSAGE.into() } else { format!("face has {n} corners, expected 3 or 4") }));
        }
        if toks.len() < n + 1 {
            return Err(err(line, format!("face announces {n} corners but lists {}", toks.len() - 1)));
        }
        let mut c = [0u32; 4];
        for j in 0..n {
            let i = parse::<usize>(toks[j + 1]).filter(|&i| i < nv).ok_or_else(|| {
                err(line, format!("face corner {:?} is not a vertex index below {nv}", String::from_utf8_lossy(toks[j + 1])))
            })?;
            c[j] = i as u32;
        }
        if n == 3 {
            tris.push([c[0], c[1], c[2]]);
        } else {
            quads.push(c);
        }
    }
    let quads_split = quads.len();
    tris.extend(split_quads(&v, &quads));
    Ok(RawSurface { v, f: tris, quads_split })
}

fn parse<T: std::str::FromStr>(t: &[u8]) -> Option<T> {
    std::str::from_utf8(t).ok()?.parse::<T>().ok()
}

/// Reads and parses an OFF file; the file is only read.
pub fn read_off(path: &std::path::Path) -> Result<RawSurface> {
    let bytes = std::fs::read(path)
        .map_err(|e| MeccanoError::InvalidInput(format!("{}: cannot read ({e})", path.display())))?;
    parse_off(&bytes, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::tests::assert_errors_name_lines;

    #[test]
    fn reads_comments_extra_spaces_colours_and_quads() {
        let text = b"# a cube\nOFF\n8  6   12\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1 # top\n\
4 0 3 2 1 255 0 0\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";
        let s = parse_off(text, "c.off").unwrap();
        assert_eq!((s.v.len(), s.f.len(), s.quads_split), (8, 12, 6));
        let s = parse_off(b"COFF 3 1 0\n0 0 0 1 1 1 1\n1 0 0 1 1 1 1\n0 1 0 1 1 1 1\n3 0 1 2\n", "c.off").unwrap();
        assert_eq!(s.f, vec![[0, 1, 2]]);
    }

    #[test]
    fn malformed_files_name_their_line() {
        assert_errors_name_lines(parse_off, &[
            (&b"PLY\n"[..], 1),
            (b"OFF\n3 x 0\n", 2),
            (b"OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n", 4),
            (b"OFF\n5 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 2 0\n5 0 1 2 3 4\n", 8),
            (b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", 6),
            (b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n", 6),
            (b"OFF BINARY\n", 1),
        ]);
        assert!(parse_off(b"OFF\n3 1 0\n0 0 0\n", "short.off").is_err());
    }

    proptest::proptest! {
        #[test]
        fn never_panics_on_off_like_text(lines in proptest::collection::vec("(OFF|[0-9]{1,2})( -?[0-9]{1,2}(\\.[0-9])?){0,5}", 0..20)) {
            let _ = parse_off(lines.join("\n").as_bytes(), "fuzz.off");
        }
    }
}
