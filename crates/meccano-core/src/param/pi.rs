//! Pi, the inverse map: cube-boundary points to surface points.
//!
//! Each face keeps its image triangles in an adaptive grid over the unit square (a uniform
//! grid whose crowded cells are grids again, because mean value maps shrink some regions by
//! orders of magnitude); a query point finds its cell, the parametric triangle that holds it,
//! and interpolates the surface position barycentrically. Batches run in parallel.

use super::cube::{self, Face};
use crate::error::{MeccanoError, Result};
use crate::geometry::Point3;
use rayon::prelude::*;

/// A parametric triangle prepared for barycentric coordinates: lambda_{1,2} = inv (q - o).
#[derive(Debug, Clone, Copy)]
struct ParamTri {
    o: [f64; 2],
    inv: [[f64; 2]; 2],
    verts: [u32; 3],
    /// Triangle id in the refined triangle list.
    id: u32,
}

#[derive(Debug, Clone, Copy)]
enum Node {
    Leaf { start: u32, len: u32 },
    Grid { x0: f64, y0: f64, w: f64, r: u32, first: u32 },
}

#[derive(Debug, Clone)]
struct FaceIndex {
    tris: Vec<ParamTri>,
    nodes: Vec<Node>,
    /// Leaf contents in leaf order (indices into `tris`): a triangle lies in every leaf it
    /// overlaps, at most ITEMS_PER_TRIANGLE per triangle in all.
    items: Vec<u32>,
}

/// Point location over the six faces.
#[derive(Debug, Clone)]
pub struct PiIndex {
    faces: Vec<FaceIndex>,
}

const LEAF: usize = 8;
const MAX_DEPTH: usize = 10;
/// Bound on the leaf lists' length over the triangle count (see [`build`]); nefertiti's
/// faces hold 10-11 per triangle without it.
const ITEMS_PER_TRIANGLE: usize = 32;
/// Padding of triangle boxes, so points on cell borders find their triangle.
const PAD: f64 = 1e-12;

impl PiIndex {
    /// f #F by 3, label #F (cube face), uvw #V by 3 unit-cube positions of a validated map.
    pub fn new(f: &[[u32; 3]], label: &[Face], uvw: &[Point3]) -> PiIndex {
        let patch: Vec<u32> = label.iter().map(|&l| l as u32).collect();
        let frames: Vec<(usize, usize)> = (0..6u8).map(cube::frame).collect();
        PiIndex::from_patches(f, &patch, &frames, &[[0.0, 0.0, 1.0]; 6], uvw)
    }

    /// The index of any patch layout: patch #F (patch of each triangle), frames #patches
    /// (the two coordinates of a patch's plane), squares #patches (lower corner and side of a
    /// square holding each patch's frame image), uvw #V by 3 positions of a validated map.
    pub fn from_patches(f: &[[u32; 3]], patch: &[u32], frames: &[(usize, usize)], squares: &[[f64; 3]], uvw: &[Point3]) -> PiIndex {
        let mut members: Vec<Vec<u32>> = vec![Vec::new(); frames.len()];
        for (t, &p) in patch.iter().enumerate() {
            members[p as usize].push(t as u32);
        }
        let faces = (0..frames.len())
            .into_par_iter()
            .map(|face| {
                let (u, v) = frames[face];
                let st = |i: u32| [uvw[i as usize][u], uvw[i as usize][v]];
                let mut tris = Vec::with_capacity(members[face].len());
                let mut corners = Vec::with_capacity(members[face].len());
                for &t in &members[face] {
                    let tri = f[t as usize];
                    let [a, b, c] = tri.map(st);
                    let (e1, e2) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
                    let det = e1[0] * e2[1] - e1[1] * e2[0];
                    let inv = [[e2[1] / det, -e2[0] / det], [-e1[1] / det, e1[0] / det]];
                    tris.push(ParamTri { o: a, inv, verts: tri, id: t });
                    corners.push([a, b, c]);
                }
                let mut fi = FaceIndex { tris, nodes: Vec::new(), items: Vec::new() };
                build(&mut fi, &corners, squares[face]);
                fi
            })
            .collect();
        PiIndex { faces }
    }

    /// Locates frame point st on patch `face`: (refined triangle id, barycentric coordinates).
    #[inline]
    pub fn locate(&self, face: u32, st: [f64; 2]) -> (u32, [u32; 3], [f64; 3]) {
        let fi = &self.faces[face as usize];
        let mut node = fi.nodes[0];
        loop {
            match node {
                Node::Grid { x0, y0, w, r, first } => {
                    let cell = |x: f64, x0: f64| (((x - x0) / w * r as f64) as i64).clamp(0, r as i64 - 1) as u32;
                    node = fi.nodes[(first + cell(st[1], y0) * r + cell(st[0], x0)) as usize];
                }
                Node::Leaf { start, len } => {
                    let run = &fi.items[start as usize..(start + len) as usize];
                    let mut best = (f64::NEG_INFINITY, 0usize, [0.0; 3]);
                    for (k, t) in run.iter().map(|&i| &fi.tris[i as usize]).enumerate() {
                        let (dx, dy) = (st[0] - t.o[0], st[1] - t.o[1]);
                        let l1 = t.inv[0][0] * dx + t.inv[0][1] * dy;
                        let l2 = t.inv[1][0] * dx + t.inv[1][1] * dy;
                        let l = [1.0 - l1 - l2, l1, l2];
                        let m = l[0].min(l[1]).min(l[2]);
                        if m > best.0 {
                            best = (m, k, l);
                            if m >= 0.0 {
                                break;
                            }
                        }
                    }
                    let (_, k, mut l) = best;
                    if best.0 < 0.0 {
                        // Round-off just outside the nearest triangle: project onto it.
                        l = l.map(|x| x.max(0.0));
                        let s = l[0] + l[1] + l[2];
                        l = l.map(|x| x / s);
                    }
                    let t = &fi.tris[run[k] as usize];
                    return (t.id, t.verts, l);
                }
            }
        }
    }
}

/// The x-range of triangle p within the horizontal strip [y0, y1], both padded by PAD; None if
/// the triangle misses the strip.
fn strip_span(p: &[[f64; 2]; 3], y0: f64, y1: f64) -> Option<(f64, f64)> {
    let (y0, y1) = (y0 - PAD, y1 + PAD);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..3 {
        let (a, b) = (p[k], p[(k + 1) % 3]);
        let (ya, yb) = (a[1].min(b[1]), a[1].max(b[1]));
        if yb < y0 || ya > y1 {
            continue;
        }
        if yb - ya <= 0.0 {
            lo = lo.min(a[0].min(b[0]));
            hi = hi.max(a[0].max(b[0]));
            continue;
        }
        // The part of edge ab inside the strip: x at its two clamped ends.
        for y in [ya.max(y0), yb.min(y1)] {
            let s = ((y - a[1]) / (b[1] - a[1])).clamp(0.0, 1.0);
            let x = a[0] + s * (b[0] - a[0]);
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    (lo <= hi).then_some((lo - PAD, hi + PAD))
}

/// Fills `fi`'s nodes and leaf lists for the square sq = [x0, x0 + w] x [y0, y0 + w] holding
/// the triangles with corner positions `tris`. The crowdest leaf is split first, into a grid of
/// about two cells per triangle, and a triangle goes into the cells it overlaps (row by row, not
/// every cell of its bounding box). Splits stop at LEAF triangles, at MAX_DEPTH, when a split
/// does not thin a list out (a vertex's whole fan in one cell), or when the lists would hold
/// more than ITEMS_PER_TRIANGLE entries per triangle: a bundle of parallel needles thins out
/// only as the square root of its size per split while its copies multiply (a 2,000-needle
/// fan filled 4.3 GB in 165 s with an unbounded split), so the budget keeps the build linear
/// and leaves the last crowded leaves to a scan.
fn build(fi: &mut FaceIndex, tris: &[[[f64; 2]; 3]], sq: [f64; 3]) {
    let n = tris.len();
    let budget = ITEMS_PER_TRIANGLE * n + 4096;
    let mut total = n;
    fi.nodes = vec![Node::Leaf { start: 0, len: 0 }];
    // Per node: its list while it is a leaf, its square and depth.
    let mut lists: Vec<Vec<u32>> = vec![(0..n as u32).collect()];
    let mut squares: Vec<([f64; 3], usize)> = vec![(sq, 0)];
    let mut heap = std::collections::BinaryHeap::from([(n, std::cmp::Reverse(0usize))]);
    while let Some((m, std::cmp::Reverse(at))) = heap.pop() {
        if m <= LEAF {
            break;
        }
        let (sq, depth) = squares[at];
        if depth >= MAX_DEPTH {
            continue;
        }
        let Some((r, start, cells)) = split(tris, &lists[at], sq, depth > 0, (budget + m).saturating_sub(total)) else { continue };
        total += cells.len() - m;
        lists[at] = Vec::new();
        let first = fi.nodes.len();
        let h = sq[2] / r as f64;
        fi.nodes[at] = Node::Grid { x0: sq[0], y0: sq[1], w: sq[2], r: r as u32, first: first as u32 };
        for c in 0..r * r {
            let list = cells[start[c]..start[c + 1]].to_vec();
            heap.push((list.len(), std::cmp::Reverse(first + c)));
            fi.nodes.push(Node::Leaf { start: 0, len: 0 });
            lists.push(list);
            squares.push(([sq[0] + (c % r) as f64 * h, sq[1] + (c / r) as f64 * h, h], depth + 1));
        }
    }
    fi.items = Vec::with_capacity(total);
    for (node, list) in fi.nodes.iter_mut().zip(&lists) {
        if let Node::Leaf { start, len } = node {
            (*start, *len) = (fi.items.len() as u32, list.len() as u32);
            fi.items.extend_from_slice(list);
        }
    }
}

/// The grid that splits square sq holding triangles `items`: its side r, and the cells' lists
/// as one compressed array (cell c holds cells[start[c]..start[c + 1]]). About two cells per
/// triangle (short leaf runs: measured ~1.5x faster queries than one cell per two triangles on
/// nefertiti), coarser while the lists would hold more than `allowed` entries; None when no grid
/// fits or the split would not thin the lists out (`thin`: checked below the root).
fn split(tris: &[[[f64; 2]; 3]], items: &[u32], sq: [f64; 3], thin: bool, allowed: usize) -> Option<(usize, Vec<usize>, Vec<u32>)> {
    let mut r = ((2.0 * items.len() as f64).sqrt().ceil() as usize).clamp(2, 2048);
    loop {
        match grid(tris, items, sq, r, thin, allowed) {
            Err(true) if r > 2 => r /= 2,
            Err(_) => return None,
            Ok((start, cells)) => return Some((r, start, cells)),
        }
    }
}

/// The r by r grid of `split`, or Err(whether it was too large).
fn grid(tris: &[[[f64; 2]; 3]], items: &[u32], sq: [f64; 3], r: usize, thin: bool, allowed: usize) -> std::result::Result<(Vec<usize>, Vec<u32>), bool> {
    let [x0, y0, w] = sq;
    let h = w / r as f64;
    let cell = |x: f64, x0: f64| (((x - x0) / h).floor() as i64).clamp(0, r as i64 - 1) as usize;
    // Calls visit(cell) for every cell triangle k overlaps (within PAD).
    let cover = |k: u32, visit: &mut dyn FnMut(usize)| {
        let p = &tris[k as usize];
        let (ylo, yhi) = p.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| (a.min(q[1]), b.max(q[1])));
        for iy in cell(ylo - PAD, y0)..=cell(yhi + PAD, y0) {
            let row = y0 + iy as f64 * h;
            if let Some((a, b)) = strip_span(p, row, row + h) {
                for ix in cell(a, x0)..=cell(b, x0) {
                    visit(iy * r + ix);
                }
            }
        }
    };
    let mut start = vec![0usize; r * r + 1];
    for &k in items {
        cover(k, &mut |c| start[c + 1] += 1);
    }
    for i in 0..r * r {
        start[i + 1] += start[i];
    }
    let most = (0..r * r).map(|i| start[i + 1] - start[i]).max().unwrap_or(0);
    if start[r * r] > allowed {
        return Err(true);
    }
    if thin && most == items.len() {
        return Err(false);
    }
    let mut fill = start.clone();
    let mut cells = vec![0u32; start[r * r]];
    for &k in items {
        cover(k, &mut |c| {
            cells[fill[c]] = k;
            fill[c] += 1;
        });
    }
    Ok((start, cells))
}

/// The cube face holding unit-cube point q (lowest face id on edges and corners), within
/// `tol` of the boundary; None if q is off the cube boundary.
#[inline]
pub fn face_of_point(q: Point3, tol: f64) -> Option<Face> {
    if q.iter().any(|&c| !(c >= -tol && c <= 1.0 + tol)) {
        return None;
    }
    (0..6u8).find(|&face| (q[cube::axis(face)] - cube::side(face) as f64).abs() <= tol)
}

/// Evaluates Pi on a batch of unit-cube points.
/// Inputs: index (of the map), v #V by 3 surface positions of the refined mesh, q #P by 3
/// unit-cube points on the boundary (within tol).
/// Outputs: surface points #P by 3 and refined triangle ids #P; or PointOffCube for the first
/// point that is not on the cube boundary.
pub fn pi_unit(index: &PiIndex, v: &[Point3], q: &[Point3], tol: f64) -> Result<(Vec<Point3>, Vec<u32>)> {
    let mut pts = vec![[0.0; 3]; q.len()];
    let mut ids = vec![0u32; q.len()];
    const CHUNK: usize = 4096;
    let bad: Option<usize> = pts
        .par_chunks_mut(CHUNK)
        .zip(ids.par_chunks_mut(CHUNK))
        .enumerate()
        .filter_map(|(c, (pc, ic))| {
            for (k, (p, id)) in pc.iter_mut().zip(ic.iter_mut()).enumerate() {
                let i = c * CHUNK + k;
                let Some(one) = pi_unit_one(index, v, q[i], tol) else { return Some(i) };
                (*p, *id) = one;
            }
            None
        })
        .min();
    if let Some(i) = bad {
        return Err(MeccanoError::PointOffCube { index: i, distance: distance_to_boundary(q[i]) });
    }
    Ok((pts, ids))
}

/// Pi of one unit-cube point (as [`pi_unit`] computes each point of a batch, without its
/// buffers and threads: the sliding nodes of SUS ask for one point at a time, from inside a
/// parallel sweep); None if q is off the cube boundary.
#[inline]
pub fn pi_unit_one(index: &PiIndex, v: &[Point3], q: Point3, tol: f64) -> Option<(Point3, u32)> {
    let face = face_of_point(q, tol)?;
    let st = cube::to_face(face, q).map(|x| x.clamp(0.0, 1.0));
    let (t, verts, l) = index.locate(face as u32, st);
    let [a, b, d] = verts.map(|j| v[j as usize]);
    Some(([0, 1, 2].map(|k| l[0] * a[k] + l[1] * b[k] + l[2] * d[k]), t))
}

/// Euclidean distance of a unit-cube point to the cube's boundary.
pub fn distance_to_boundary(q: Point3) -> f64 {
    let excess: f64 = q.iter().map(|&c| (-c).max(c - 1.0).max(0.0).powi(2)).sum();
    if excess > 0.0 {
        excess.sqrt()
    } else {
        q.iter().map(|&c| c.min(1.0 - c)).fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vertex of valence 4k at the square's centre, its fan's needles running to the border
    /// in every direction (diagonal needles' boxes cover whole grids).
    fn fan(k: usize) -> (Vec<[u32; 3]>, Vec<Point3>) {
        let mut uvw = vec![[0.5, 0.5, 1.0]];
        for side in 0..4 {
            for i in 0..k {
                let s = i as f64 / k as f64;
                uvw.push(match side {
                    0 => [s, 0.0, 1.0],
                    1 => [1.0, s, 1.0],
                    2 => [1.0 - s, 1.0, 1.0],
                    _ => [0.0, 1.0 - s, 1.0],
                });
            }
        }
        let n = 4 * k as u32;
        ((0..n).map(|i| [0, 1 + i, 1 + (i + 1) % n]).collect(), uvw)
    }

    #[test]
    fn a_needle_fan_is_indexed_in_linear_space_and_every_point_found() {
        let (f, uvw) = fan(500);
        let index = PiIndex::new(&f, &vec![5; f.len()], &uvw);
        let fi = &index.faces[5];
        assert!(fi.items.len() <= ITEMS_PER_TRIANGLE * f.len() + 4096, "{} entries for {} triangles", fi.items.len(), f.len());
        let mut s = 7u64;
        let mut u = move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..20_000 {
            let st = [u(), u()];
            let (_, verts, l) = index.locate(5, st);
            let p = verts.map(|i| cube::to_face(5, uvw[i as usize]));
            let back = [0, 1].map(|k| l[0] * p[0][k] + l[1] * p[1][k] + l[2] * p[2][k]);
            assert!((back[0] - st[0]).abs() < 1e-12 && (back[1] - st[1]).abs() < 1e-12, "{st:?} located at {back:?}");
        }
    }
}
