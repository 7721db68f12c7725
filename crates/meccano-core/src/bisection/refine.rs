//! Conforming recursive refinement (Kossaczky 1994, ALBERTA's `refine_3d`).
//!
//! The refinement patch of an edge E is the set of leaves containing E; it is found by walking
//! around E through face neighbours (faces 2 and 3 of each element contain its refinement edge).
//! A leaf is bisected only together with its whole patch, once every member's refinement edge
//! is E; members with another refinement edge are refined first, recursively (an explicit
//! stack here). Each patch bisection maps a conforming mesh to a conforming mesh, so the
//! neighbour lists are always exact and no hanging node ever exists, even transiently.

use super::forest::{Forest, NodeHook, NONE};
use super::{BisectionError, Result, CHILD_FACE_OF_PARENT, MAX_LEVEL};

/// Deeper recursion than this means the labelling is not compatible (Kossaczky meshes need a
/// depth of a few times the level difference).
const MAX_RECURSION: usize = 4 * MAX_LEVEL as usize + 64;

/// The two faces of `e`'s local numbering that contain both `a` and `b` (which must be
/// vertices of `e`): the faces opposite the other two vertices.
#[inline]
fn faces_containing(v: &[u32; 4], a: u32, b: u32) -> [usize; 2] {
    let mut f = [0usize; 2];
    let mut k = 0;
    for (i, &x) in v.iter().enumerate() {
        if x != a && x != b {
            f[k & 1] = i;
            k += 1;
        }
    }
    debug_assert_eq!(k, 2, "edge not in element");
    f
}

impl Forest {
    /// The leaves containing edge `(a, b)`, starting from leaf `t`, in walking order.
    /// Requires a conforming leaf mesh.
    pub(super) fn edge_patch(&self, t: u32, a: u32, b: u32, out: &mut Vec<u32>) {
        out.clear();
        out.push(t);
        let [f0, f1] = faces_containing(&self.verts[t as usize], a, b);
        if self.walk_around_edge(t, self.neigh[t as usize][f0], a, b, out) == t {
            return; // closed ring around an inner edge
        }
        // Open fan around a boundary edge: walk the other way too.
        self.walk_around_edge(t, self.neigh[t as usize][f1], a, b, out);
    }

    /// Walks from `t` into `cur` and on through faces containing `(a, b)`, pushing every
    /// element met, until the boundary (returns `NONE`) or back at `t` (returns `t`).
    fn walk_around_edge(&self, t: u32, mut cur: u32, a: u32, b: u32, out: &mut Vec<u32>) -> u32 {
        let mut prev = t;
        while cur != NONE && cur != t {
            out.push(cur);
            let nb = &self.neigh[cur as usize];
            let [g0, g1] = faces_containing(&self.verts[cur as usize], a, b);
            let next = if nb[g0] == prev { nb[g1] } else { nb[g0] };
            prev = cur;
            cur = next;
        }
        cur
    }

    /// Bisects every element of a compatible patch around `(a, b)` (all leaves whose refinement
    /// edge is `(a, b)` in either order) with one shared midpoint; fixes all neighbour lists.
    /// `created` receives the new children.
    pub(super) fn bisect_patch(
        &mut self,
        patch: &[u32],
        a: u32,
        b: u32,
        hook: &mut impl NodeHook,
        created: &mut Vec<u32>,
    ) -> Result<()> {
        for &p in patch {
            let level = self.level[p as usize];
            if level >= MAX_LEVEL {
                return Err(BisectionError::TooDeep { element: p, level, max: MAX_LEVEL });
            }
        }
        let m = self.new_midpoint(a, b, hook);
        for &p in patch {
            let c = self.alloc_pair();
            self.write_children(p, c, m);
            created.push(c);
            created.push(c + 1);
        }
        for &p in patch {
            let pu = p as usize;
            let pv = self.verts[pu];
            let pn = self.neigh[pu];
            let t = self.element_type(p) as usize;
            let c = self.child[pu];
            for k in 0..2u32 {
                let ck = c + k;
                let mut nb = [NONE; 4];
                for j in 0..4 {
                    nb[j] = match CHILD_FACE_OF_PARENT[t][k as usize][j] {
                        None => c + (1 - k),
                        Some(f) if f >= 2 => {
                            // Half of a face containing the edge: the neighbour is in the patch;
                            // take its child on the same end of the edge as this child.
                            let q = pn[f];
                            if q == NONE {
                                NONE
                            } else {
                                let qc = self.child[q as usize];
                                if self.verts[q as usize][0] == pv[k as usize] {
                                    qc
                                } else {
                                    qc + 1
                                }
                            }
                        }
                        Some(f) => {
                            // Faces 0 and 1 do not contain the edge: the neighbour keeps its
                            // place but must now point at the child.
                            let q = pn[f];
                            if q != NONE {
                                let qn = &mut self.neigh[q as usize];
                                let slot = qn.iter().position(|&x| x == p).expect("neighbour lists are symmetric");
                                qn[slot] = ck;
                            }
                            q
                        }
                    };
                }
                self.neigh[ck as usize] = nb;
            }
        }
        Ok(())
    }

    /// Bisects leaf `t` once, refining whatever else the conforming closure needs first.
    fn refine_leaf(
        &mut self,
        t: u32,
        stack: &mut Vec<u32>,
        patch: &mut Vec<u32>,
        hook: &mut impl NodeHook,
        created: &mut Vec<u32>,
    ) -> Result<()> {
        stack.clear();
        stack.push(t);
        while let Some(&s) = stack.last() {
            if !self.is_leaf(s) {
                stack.pop();
                continue;
            }
            let [a, b, _, _] = self.verts[s as usize];
            self.edge_patch(s, a, b, patch);
            let incompatible = patch.iter().copied().find(|&q| {
                let v = self.verts[q as usize];
                !((v[0] == a && v[1] == b) || (v[0] == b && v[1] == a))
            });
            match incompatible {
                Some(q) => {
                    if stack.len() > MAX_RECURSION {
                        return Err(BisectionError::RefinementDidNotTerminate { element: t, depth: MAX_RECURSION });
                    }
                    stack.push(q);
                }
                None => {
                    self.bisect_patch(patch, a, b, hook, created)?;
                    stack.pop();
                }
            }
        }
        Ok(())
    }

    /// Bisects each marked leaf once and, recursively, every other leaf needed to keep the mesh
    /// conforming. A marked leaf already bisected by the closure of an earlier one is not
    /// bisected again.
    ///
    /// Inputs: `marked` #M leaf ids (any order, repeats allowed).
    /// Output: the leaves created by this call that are still leaves, in increasing id order.
    /// Errors: a mark that is not a current leaf (nothing is changed then); an element at
    /// [`MAX_LEVEL`] (the mesh stays conforming: patches are bisected whole).
    pub fn refine(&mut self, marked: &[u32]) -> Result<Vec<u32>> {
        self.refine_with(marked, &mut ())
    }

    /// [`Forest::refine`] with a hook told about every node created.
    pub fn refine_with(&mut self, marked: &[u32], hook: &mut impl NodeHook) -> Result<Vec<u32>> {
        for &e in marked {
            self.check_leaf(e as u64)?;
        }
        let mut order = marked.to_vec();
        order.sort_unstable();
        order.dedup();
        let (mut stack, mut patch, mut created) = (Vec::new(), Vec::with_capacity(16), Vec::new());
        for &t in &order {
            if self.is_leaf(t) {
                self.refine_leaf(t, &mut stack, &mut patch, hook, &mut created)?;
            }
        }
        created.retain(|&e| self.is_leaf(e));
        created.sort_unstable();
        Ok(created)
    }

    /// Bisects each marked leaf `times` times: each round marks the leaf descendants of the
    /// previous round's marks ("refine by h/2" is `times = 3`). Returns the leaves created by
    /// the whole call that are still leaves, in increasing id order.
    pub fn refine_times(&mut self, marked: &[u32], times: u32, hook: &mut impl NodeHook) -> Result<Vec<u32>> {
        for &e in marked {
            self.check_leaf(e as u64)?;
        }
        let mut roots = marked.to_vec();
        roots.sort_unstable();
        roots.dedup();
        let mut all_new = Vec::new();
        let mut current = roots.clone();
        for _ in 0..times {
            let created = self.refine_with(&current, hook)?;
            all_new.extend_from_slice(&created);
            current = roots.iter().flat_map(|&r| self.leaf_descendants(r)).collect();
        }
        all_new.retain(|&e| self.is_leaf(e));
        all_new.sort_unstable();
        all_new.dedup();
        Ok(all_new)
    }

    /// One uniform bisection of every leaf, where every patch must already be compatible
    /// (no recursion allowed). Used to check macro labellings: `Err(q)` names a leaf whose
    /// patch around its refinement edge holds an element `q` with another refinement edge.
    pub(super) fn strict_uniform_step(&mut self) -> std::result::Result<(), (u32, u32)> {
        let (mut patch, mut created) = (Vec::new(), Vec::new());
        for t in self.leaves() {
            if !self.is_leaf(t) {
                continue;
            }
            let [a, b, _, _] = self.verts[t as usize];
            self.edge_patch(t, a, b, &mut patch);
            for &q in &patch {
                let v = self.verts[q as usize];
                if !((v[0] == a && v[1] == b) || (v[0] == b && v[1] == a)) {
                    return Err((t, q));
                }
            }
            self.bisect_patch(&patch, a, b, &mut (), &mut created).map_err(|_| (t, t))?;
        }
        Ok(())
    }
}
