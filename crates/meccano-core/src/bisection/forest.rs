//! The persistent refinement forest: every element ever created (macro elements are the roots),
//! its children, parent, neighbours, and the nodes with their exact (dyadic) coordinates.
//!
//! Storage is a struct of arrays with `u32` ids, about 42 bytes per element slot and 33 bytes
//! per node; a binary forest has about two element slots per leaf and a Kossaczky mesh about
//! one node per six leaves, so ~90 bytes per leaf in all. Children of an element occupy two
//! consecutive slots `(c, c + 1)`, so one `u32` links both. Neighbour lists are kept only
//! meaningful for leaves (an inner element's list is what it was when it was bisected).
//! Slots freed by coarsening are reused by later refinement.

use super::macro_mesh::MacroMesh;
use super::{BisectionError, Result, CHILD_VERTEX};
use crate::geometry::Point3;
use rayon::prelude::*;

/// "No element / no node" (boundary neighbour, root's parent, leaf's child).
pub const NONE: u32 = u32::MAX;
/// `child` value of a free element slot.
const FREE: u32 = u32::MAX - 1;
const TYPE_MASK: u8 = 0b011;
const NEGATIVE: u8 = 0b100;

/// Faces opposite each vertex, ordered so that their right-hand normal points outward for a
/// positively oriented tetrahedron (same table as `geometry::quality`).
pub const OUTWARD_FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// Called when refinement creates a node and when coarsening removes one. `node` is the
/// midpoint of the edge `(a, b)` (forest node ids). The forest's own node data is interpolated
/// linearly before `created` runs, so hooks only need this for non-linear data.
pub trait NodeHook {
    fn created(&mut self, _node: u32, _a: u32, _b: u32) {}
    fn removed(&mut self, _node: u32, _a: u32, _b: u32) {}
}
impl NodeHook for () {}

/// The leaf mesh, ready for numpy. Nodes are the live forest nodes in increasing id order.
#[derive(Debug, Clone, PartialEq)]
pub struct LeafMesh {
    /// #P by 3 exact parametric (meccano) coordinates.
    pub points: Vec<Point3>,
    /// #T by 4 indices into `points`, positively oriented.
    pub tets: Vec<[u32; 4]>,
    /// #T forest element id of each leaf (increasing).
    pub leaf_ids: Vec<u32>,
    /// #T forest id of each leaf's parent ([`NONE`] for a macro element).
    pub parent: Vec<u32>,
    /// #T number of bisections from the macro element.
    pub level: Vec<u8>,
    /// #P forest node id of each point.
    pub node_ids: Vec<u32>,
}

/// One face of the leaf mesh on the domain boundary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryFace {
    /// Forest id of the leaf owning the face.
    pub leaf: u32,
    /// Face index in the leaf's positively oriented output order (`LeafMesh::tets`), i.e. the
    /// face opposite that local vertex.
    pub local_face: u8,
    /// Forest node ids, ordered so the right-hand normal points out of the domain.
    pub nodes: [u32; 3],
    /// The macro element the leaf descends from.
    pub macro_element: u32,
}

#[derive(Debug, PartialEq, Default)]
pub struct Forest {
    // Nodes.
    pub(super) coords: Vec<Point3>,
    /// Edge whose midpoint the node is; `[NONE, NONE]` for macro nodes.
    pub(super) node_edge: Vec<[u32; 2]>,
    pub(super) node_alive: Vec<bool>,
    pub(super) free_nodes: Vec<u32>,
    pub(super) n_live_nodes: usize,
    pub(super) n_macro_nodes: u32,
    pub(super) data_dim: usize,
    pub(super) node_data: Vec<f64>,
    // Elements.
    pub(super) verts: Vec<[u32; 4]>,
    pub(super) neigh: Vec<[u32; 4]>,
    pub(super) parent: Vec<u32>,
    /// First child (`c`, sibling `c + 1`), [`NONE`] for a leaf, `FREE` for an unused slot.
    pub(super) child: Vec<u32>,
    /// Bits 0-1: element type; bit 2: negatively oriented local numbering.
    pub(super) info: Vec<u8>,
    pub(super) level: Vec<u8>,
    pub(super) free_pairs: Vec<u32>,
    pub(super) n_macro: u32,
    pub(super) n_leaves: usize,
}

/// `clone_from` reuses the target's storage: an adaptive mesh copies its forest for undo at every
/// adapt, into the same arrays each time instead of freshly allocated ones.
impl Clone for Forest {
    fn clone(&self) -> Self {
        let mut f = Forest::default();
        f.clone_from(self);
        f
    }
    fn clone_from(&mut self, s: &Self) {
        self.coords.clone_from(&s.coords);
        self.node_edge.clone_from(&s.node_edge);
        self.node_alive.clone_from(&s.node_alive);
        self.free_nodes.clone_from(&s.free_nodes);
        self.node_data.clone_from(&s.node_data);
        self.verts.clone_from(&s.verts);
        self.neigh.clone_from(&s.neigh);
        self.parent.clone_from(&s.parent);
        self.child.clone_from(&s.child);
        self.info.clone_from(&s.info);
        self.level.clone_from(&s.level);
        self.free_pairs.clone_from(&s.free_pairs);
        self.n_live_nodes = s.n_live_nodes;
        self.n_macro_nodes = s.n_macro_nodes;
        self.data_dim = s.data_dim;
        self.n_macro = s.n_macro;
        self.n_leaves = s.n_leaves;
    }
}

impl Forest {
    /// The forest whose roots are the elements of a validated macro mesh (see
    /// [`super::check_macro`]); macro element `i` is forest element `i`, macro node `j` is
    /// forest node `j`.
    pub fn new(m: &MacroMesh) -> Forest {
        let n = m.tets.len();
        let info = (0..n).map(|e| m.types[e] | if m.negative[e] { NEGATIVE } else { 0 }).collect();
        Forest {
            coords: m.points.clone(),
            node_edge: vec![[NONE, NONE]; m.points.len()],
            node_alive: vec![true; m.points.len()],
            free_nodes: Vec::new(),
            n_live_nodes: m.points.len(),
            n_macro_nodes: m.points.len() as u32,
            data_dim: 0,
            node_data: Vec::new(),
            verts: m.tets.clone(),
            neigh: m.neighbours.clone(),
            parent: vec![NONE; n],
            child: vec![NONE; n],
            info,
            level: vec![0; n],
            free_pairs: Vec::new(),
            n_macro: n as u32,
            n_leaves: n,
        }
    }

    // ---- queries -------------------------------------------------------------------------

    /// Number of element slots (ids are `0..n_element_slots()`; some may be free).
    pub fn n_element_slots(&self) -> usize {
        self.verts.len()
    }
    pub fn n_macro_elements(&self) -> usize {
        self.n_macro as usize
    }
    pub fn n_leaves(&self) -> usize {
        self.n_leaves
    }
    /// Number of live nodes (= points of the leaf mesh).
    pub fn n_nodes(&self) -> usize {
        self.n_live_nodes
    }
    /// Number of node slots (ids are `0..n_node_slots()`; removed nodes leave holes).
    pub fn n_node_slots(&self) -> usize {
        self.coords.len()
    }
    #[inline]
    pub fn is_leaf(&self, e: u32) -> bool {
        (e as usize) < self.child.len() && self.child[e as usize] == NONE
    }
    #[inline]
    pub fn exists(&self, e: u32) -> bool {
        (e as usize) < self.child.len() && self.child[e as usize] != FREE
    }
    /// The element's ordered vertices (ALBERTA local numbering; refinement edge = first two).
    #[inline]
    pub fn vertices(&self, e: u32) -> [u32; 4] {
        self.verts[e as usize]
    }
    #[inline]
    pub fn element_type(&self, e: u32) -> u8 {
        self.info[e as usize] & TYPE_MASK
    }
    /// True when det[v1-v0, v2-v0, v3-v0] < 0 for the local numbering.
    #[inline]
    pub fn negatively_numbered(&self, e: u32) -> bool {
        self.info[e as usize] & NEGATIVE != 0
    }
    #[inline]
    pub fn level(&self, e: u32) -> u8 {
        self.level[e as usize]
    }
    /// Parent element, or `None` for a macro element.
    #[inline]
    pub fn parent(&self, e: u32) -> Option<u32> {
        let p = self.parent[e as usize];
        (p != NONE).then_some(p)
    }
    /// The two children, or `None` for a leaf.
    #[inline]
    pub fn children(&self, e: u32) -> Option<[u32; 2]> {
        let c = self.child[e as usize];
        if c == NONE || c == FREE {
            None
        } else {
            Some([c, c + 1])
        }
    }
    /// Face neighbours of a leaf (`NONE` on the boundary); face `i` is opposite vertex `i`.
    #[inline]
    pub fn neighbours(&self, e: u32) -> [u32; 4] {
        self.neigh[e as usize]
    }
    /// Exact parametric coordinates of a node.
    #[inline]
    pub fn node_coords(&self, n: u32) -> Point3 {
        self.coords[n as usize]
    }
    /// The edge a node is the midpoint of, or `None` for a macro node.
    pub fn node_edge(&self, n: u32) -> Option<[u32; 2]> {
        let e = self.node_edge[n as usize];
        (e[0] != NONE).then_some(e)
    }
    pub fn node_alive(&self, n: u32) -> bool {
        (n as usize) < self.node_alive.len() && self.node_alive[n as usize]
    }
    /// Ancestors of `e`, from its parent up to its macro element.
    pub fn ancestors(&self, e: u32) -> Vec<u32> {
        let mut out = Vec::new();
        let mut p = self.parent[e as usize];
        while p != NONE {
            out.push(p);
            p = self.parent[p as usize];
        }
        out
    }
    /// The macro element (root) `e` descends from.
    pub fn macro_of(&self, mut e: u32) -> u32 {
        while self.parent[e as usize] != NONE {
            e = self.parent[e as usize];
        }
        e
    }
    /// Vertices of `e` reordered so that the tetrahedron is positively oriented.
    #[inline]
    pub fn oriented_vertices(&self, e: u32) -> [u32; 4] {
        let v = self.verts[e as usize];
        if self.negatively_numbered(e) {
            [v[0], v[1], v[3], v[2]]
        } else {
            v
        }
    }
    /// Leaf ids in increasing order (parallel; independent of the thread count).
    pub fn leaves(&self) -> Vec<u32> {
        let child = &self.child;
        (0..child.len() as u32).into_par_iter().filter(|&e| child[e as usize] == NONE).collect()
    }
    /// Leaf descendants of `e` (itself when it is a leaf), in increasing id order.
    pub fn leaf_descendants(&self, e: u32) -> Vec<u32> {
        let mut out = Vec::new();
        let mut stack = vec![e];
        while let Some(x) = stack.pop() {
            match self.children(x) {
                Some([a, b]) => {
                    stack.push(a);
                    stack.push(b);
                }
                None => out.push(x),
            }
        }
        out.sort_unstable();
        out
    }
    /// Live node ids in increasing order.
    pub fn live_nodes(&self) -> Vec<u32> {
        let alive = &self.node_alive;
        (0..alive.len() as u32).into_par_iter().filter(|&n| alive[n as usize]).collect()
    }
    /// Checks that `e` is a current leaf, as a typed error.
    pub fn check_leaf(&self, e: u64) -> Result<u32> {
        if e < self.child.len() as u64 && self.child[e as usize] == NONE {
            Ok(e as u32)
        } else {
            Err(BisectionError::NotALeaf { element: e, n_elements: self.child.len() })
        }
    }

    // ---- leaf mesh ---------------------------------------------------------------------------

    /// Forest node id -> index among live nodes (`NONE` for removed nodes).
    pub fn compact_node_index(&self) -> Vec<u32> {
        let mut next = 0u32;
        self.node_alive
            .iter()
            .map(|&a| {
                if a {
                    next += 1;
                    next - 1
                } else {
                    NONE
                }
            })
            .collect()
    }

    /// The leaf mesh: points, positively oriented tets, leaf ids, parents, levels.
    pub fn leaf_mesh(&self) -> LeafMesh {
        let leaf_ids = self.leaves();
        let compact = self.compact_node_index();
        let node_ids = self.live_nodes();
        let points = node_ids.par_iter().map(|&n| self.coords[n as usize]).collect();
        let tets = leaf_ids
            .par_iter()
            .map(|&e| self.oriented_vertices(e).map(|v| compact[v as usize]))
            .collect();
        let parent = leaf_ids.par_iter().map(|&e| self.parent[e as usize]).collect();
        let level = leaf_ids.par_iter().map(|&e| self.level[e as usize]).collect();
        LeafMesh { points, tets, leaf_ids, parent, level, node_ids }
    }

    /// Every leaf face on the domain boundary, outward oriented, with its macro element.
    /// Ordered by leaf id, then local face.
    pub fn boundary_faces(&self) -> Vec<BoundaryFace> {
        let leaves = self.leaves();
        leaves
            .par_iter()
            .flat_map_iter(|&e| {
                let nb = self.neigh[e as usize];
                let swapped = self.negatively_numbered(e);
                let v = self.oriented_vertices(e);
                let macro_element = if nb.contains(&NONE) { self.macro_of(e) } else { NONE };
                (0..4usize).filter_map(move |out_face| {
                    // Output face i is forest face i, except 2 and 3 swap with the vertices.
                    let forest_face = if swapped && out_face >= 2 { 5 - out_face } else { out_face };
                    (nb[forest_face] == NONE).then(|| BoundaryFace {
                        leaf: e,
                        local_face: out_face as u8,
                        nodes: OUTWARD_FACES[out_face].map(|k| v[k]),
                        macro_element,
                    })
                })
            })
            .collect()
    }

    // ---- node data -------------------------------------------------------------------------

    /// Values per node of the data carried along (0 = none).
    pub fn node_data_dim(&self) -> usize {
        self.data_dim
    }

    /// Sets per-node data, `dim` values per live node in increasing node-id order (the rows
    /// of [`LeafMesh::points`]). Refinement interpolates it linearly (midpoint = mean of the
    /// edge's ends, exact for P1 fields); coarsening drops the removed node's values.
    pub fn set_node_data(&mut self, dim: usize, values: &[f64]) -> Result<()> {
        let expected = self.n_live_nodes * dim;
        if values.len() != expected {
            return Err(BisectionError::NodeDataShape {
                expected,
                nodes: self.n_live_nodes,
                dim,
                got: values.len(),
            });
        }
        self.data_dim = dim;
        self.node_data = vec![0.0; self.coords.len() * dim];
        let mut k = 0;
        for n in 0..self.coords.len() {
            if self.node_alive[n] {
                self.node_data[n * dim..(n + 1) * dim].copy_from_slice(&values[k * dim..(k + 1) * dim]);
                k += 1;
            }
        }
        Ok(())
    }

    /// The per-node data of the live nodes, `dim` values each, in increasing node-id order.
    pub fn node_data(&self) -> Vec<f64> {
        let d = self.data_dim;
        let mut out = Vec::with_capacity(self.n_live_nodes * d);
        for n in 0..self.coords.len() {
            if self.node_alive[n] {
                out.extend_from_slice(&self.node_data[n * d..(n + 1) * d]);
            }
        }
        out
    }

    /// Heap bytes held by the forest (capacities, not just lengths).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.coords.capacity() * size_of::<Point3>()
            + self.node_edge.capacity() * 8
            + self.node_alive.capacity()
            + self.free_nodes.capacity() * 4
            + self.node_data.capacity() * 8
            + self.verts.capacity() * 16
            + self.neigh.capacity() * 16
            + self.parent.capacity() * 4
            + self.child.capacity() * 4
            + self.info.capacity()
            + self.level.capacity()
            + self.free_pairs.capacity() * 4
    }

    // ---- allocation (used by refine / coarsen) ----------------------------------------------

    /// A new node at the midpoint of `(a, b)`, its data interpolated.
    pub(super) fn new_midpoint(&mut self, a: u32, b: u32, hook: &mut impl NodeHook) -> u32 {
        let (pa, pb) = (self.coords[a as usize], self.coords[b as usize]);
        let x = [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1]), 0.5 * (pa[2] + pb[2])];
        let d = self.data_dim;
        let n = match self.free_nodes.pop() {
            Some(n) => {
                self.coords[n as usize] = x;
                self.node_edge[n as usize] = [a, b];
                self.node_alive[n as usize] = true;
                n
            }
            None => {
                self.coords.push(x);
                self.node_edge.push([a, b]);
                self.node_alive.push(true);
                self.node_data.resize(self.node_data.len() + d, 0.0);
                (self.coords.len() - 1) as u32
            }
        };
        let (n_, a_, b_) = (n as usize * d, a as usize * d, b as usize * d);
        for k in 0..d {
            self.node_data[n_ + k] = 0.5 * (self.node_data[a_ + k] + self.node_data[b_ + k]);
        }
        self.n_live_nodes += 1;
        hook.created(n, a, b);
        n
    }

    pub(super) fn remove_node(&mut self, n: u32, hook: &mut impl NodeHook) {
        let [a, b] = self.node_edge[n as usize];
        hook.removed(n, a, b);
        self.node_alive[n as usize] = false;
        self.node_edge[n as usize] = [NONE, NONE];
        self.free_nodes.push(n);
        self.n_live_nodes -= 1;
    }

    /// Two consecutive free element slots; returns the first.
    pub(super) fn alloc_pair(&mut self) -> u32 {
        if let Some(c) = self.free_pairs.pop() {
            return c;
        }
        let c = self.verts.len() as u32;
        let new_len = self.verts.len() + 2;
        self.verts.resize(new_len, [NONE; 4]);
        self.neigh.resize(new_len, [NONE; 4]);
        self.parent.resize(new_len, NONE);
        self.child.resize(new_len, FREE);
        self.info.resize(new_len, 0);
        self.level.resize(new_len, 0);
        c
    }

    /// Writes the two children of `p` (bisected at midpoint `m`) into slots `c`, `c + 1`.
    /// Neighbours are left to the caller.
    #[inline]
    pub(super) fn write_children(&mut self, p: u32, c: u32, m: u32) {
        let pu = p as usize;
        let v = self.verts[pu];
        let t = (self.info[pu] & TYPE_MASK) as usize;
        let neg = self.info[pu] & NEGATIVE;
        let ct = ((t + 1) % 3) as u8;
        let level = self.level[pu] + 1;
        let full = [v[0], v[1], v[2], v[3], m];
        for k in 0..2 {
            let cu = c as usize + k;
            self.verts[cu] = CHILD_VERTEX[t][k].map(|i| full[i]);
            // Child 0 keeps the parent's orientation, child 1 too for type 0 only.
            let flip = if k == 1 && t != 0 { NEGATIVE } else { 0 };
            self.info[cu] = ct | (neg ^ flip);
            self.level[cu] = level;
            self.parent[cu] = p;
            self.child[cu] = NONE;
        }
        self.child[pu] = c;
        self.n_leaves += 1;
    }

    /// Frees the children of `p`, making it a leaf again.
    pub(super) fn free_children(&mut self, p: u32) {
        let c = self.child[p as usize];
        for k in 0..2 {
            let cu = c as usize + k;
            self.child[cu] = FREE;
            self.parent[cu] = NONE;
        }
        self.child[p as usize] = NONE;
        self.free_pairs.push(c);
        self.n_leaves -= 1;
    }

    /// Drops trailing free element pairs and removed nodes so that refining then coarsening
    /// gives back the same storage size; keeps the free lists consistent.
    pub(super) fn trim(&mut self) {
        let mut len = self.verts.len();
        while len > self.n_macro as usize && self.child[len - 1] == FREE {
            len -= 2;
        }
        if len < self.verts.len() {
            self.verts.truncate(len);
            self.neigh.truncate(len);
            self.parent.truncate(len);
            self.child.truncate(len);
            self.info.truncate(len);
            self.level.truncate(len);
            self.free_pairs.retain(|&c| (c as usize) < len);
        }
        let mut nlen = self.coords.len();
        while nlen > self.n_macro_nodes as usize && !self.node_alive[nlen - 1] {
            nlen -= 1;
        }
        if nlen < self.coords.len() {
            self.coords.truncate(nlen);
            self.node_edge.truncate(nlen);
            self.node_alive.truncate(nlen);
            self.node_data.truncate(nlen * self.data_dim);
            self.free_nodes.retain(|&n| (n as usize) < nlen);
        }
        // Reuse the lowest slots first so storage stays compact and ids deterministic.
        self.free_pairs.sort_unstable_by(|a, b| b.cmp(a));
        self.free_nodes.sort_unstable_by(|a, b| b.cmp(a));
    }
}

/// The forest's storage as plain arrays, for saving: loading them gives back a forest that
/// refines and coarsens exactly as the saved one (same element and node ids, same free slots).
/// Node data is not part of it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ForestRaw {
    pub coords: Vec<Point3>,
    /// Per node slot: the edge it is the midpoint of (`NONE` twice for macro and free nodes).
    pub node_edge: Vec<[u32; 2]>,
    pub node_alive: Vec<bool>,
    pub n_macro_nodes: u32,
    pub verts: Vec<[u32; 4]>,
    pub neigh: Vec<[u32; 4]>,
    pub parent: Vec<u32>,
    /// First child, `NONE` for a leaf, `u32::MAX - 1` for a free slot.
    pub child: Vec<u32>,
    /// Bits 0-1 element type, bit 2 negative local numbering.
    pub info: Vec<u8>,
    pub level: Vec<u8>,
    pub n_macro: u32,
}

impl Forest {
    /// The storage arrays (see [`ForestRaw`]).
    pub fn to_raw(&self) -> ForestRaw {
        ForestRaw {
            coords: self.coords.clone(),
            node_edge: self.node_edge.clone(),
            node_alive: self.node_alive.clone(),
            n_macro_nodes: self.n_macro_nodes,
            verts: self.verts.clone(),
            neigh: self.neigh.clone(),
            parent: self.parent.clone(),
            child: self.child.clone(),
            info: self.info.clone(),
            level: self.level.clone(),
            n_macro: self.n_macro,
        }
    }

    /// A forest from saved storage arrays. Checks that the arrays agree in length, that every
    /// id is in range and that parent and child links are mutual; the free lists and counts are
    /// rebuilt as [`Forest::trim`] leaves them. Errors name the first inconsistency.
    pub fn from_raw(r: ForestRaw) -> std::result::Result<Forest, String> {
        let ne = r.verts.len();
        let nn = r.coords.len();
        if [r.neigh.len(), r.parent.len(), r.child.len(), r.info.len(), r.level.len()].iter().any(|&l| l != ne) {
            return Err(format!("element arrays differ in length (verts {ne}, neigh {}, parent {}, child {}, info {}, level {})", r.neigh.len(), r.parent.len(), r.child.len(), r.info.len(), r.level.len()));
        }
        if r.node_edge.len() != nn || r.node_alive.len() != nn {
            return Err(format!("node arrays differ in length (coords {nn}, node_edge {}, node_alive {})", r.node_edge.len(), r.node_alive.len()));
        }
        if r.n_macro as usize > ne || r.n_macro == 0 || r.n_macro_nodes as usize > nn || (ne - r.n_macro as usize) % 2 != 0 {
            return Err(format!("{} macro elements of {ne} slots, {} macro nodes of {nn}", r.n_macro, r.n_macro_nodes));
        }
        let (mut n_leaves, mut free_pairs) = (0usize, Vec::new());
        for e in 0..ne {
            let c = r.child[e];
            if c == FREE {
                if e >= r.n_macro as usize && (e - r.n_macro as usize) % 2 == 0 {
                    free_pairs.push(e as u32);
                }
                continue;
            }
            let v = r.verts[e];
            if v.iter().any(|&x| x as usize >= nn || !r.node_alive[x as usize]) {
                return Err(format!("element {e} uses a node that does not exist: {v:?}"));
            }
            if r.info[e] & TYPE_MASK > 2 {
                return Err(format!("element {e} has type {}", r.info[e] & TYPE_MASK));
            }
            let p = r.parent[e];
            let linked = p != NONE && (p as usize) < ne && (r.child[p as usize] == e as u32 || r.child[p as usize].wrapping_add(1) == e as u32);
            if (e < r.n_macro as usize) != (p == NONE) || (p != NONE && !linked) {
                return Err(format!("element {e} and its parent {p} do not link to each other"));
            }
            if c == NONE {
                n_leaves += 1;
                if r.neigh[e].iter().any(|&x| x != NONE && (x as usize >= ne || r.child[x as usize] != NONE)) {
                    return Err(format!("leaf {e} has a neighbour that is not a leaf: {:?}", r.neigh[e]));
                }
            } else if c as usize + 1 >= ne || r.parent[c as usize] != e as u32 || r.parent[c as usize + 1] != e as u32 {
                return Err(format!("element {e} and its children {c}, {} do not link to each other", c as u64 + 1));
            }
        }
        let mut free_nodes = Vec::new();
        let mut n_live_nodes = 0;
        for n in 0..nn {
            if r.node_alive[n] {
                n_live_nodes += 1;
                let [a, b] = r.node_edge[n];
                if (n < r.n_macro_nodes as usize) != (a == NONE) || (a != NONE && (a as usize >= nn || b as usize >= nn)) {
                    return Err(format!("node {n} has edge {:?}", r.node_edge[n]));
                }
            } else {
                free_nodes.push(n as u32);
            }
        }
        free_pairs.sort_unstable_by(|a, b| b.cmp(a));
        free_nodes.sort_unstable_by(|a, b| b.cmp(a));
        Ok(Forest {
            coords: r.coords,
            node_edge: r.node_edge,
            node_alive: r.node_alive,
            free_nodes,
            n_live_nodes,
            n_macro_nodes: r.n_macro_nodes,
            data_dim: 0,
            node_data: Vec::new(),
            verts: r.verts,
            neigh: r.neigh,
            parent: r.parent,
            child: r.child,
            info: r.info,
            level: r.level,
            free_pairs,
            n_macro: r.n_macro,
            n_leaves,
        })
    }
}
