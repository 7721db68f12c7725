//! The meccano mesh that refines and coarsens in place (paper, Section 4): the mesher's product
//! for adaptive finite elements.
//!
//! It keeps what the pipeline builds and normally drops: the Kossaczky forest, each node's
//! position in the solid and in the meccano (unit cube), the boundary flags and Pi. The output
//! mesh is always the forest's leaf mesh plus the chord layer ([`super::chords`]), rebuilt from
//! the forest after each change (a pure function of it), and its nodes are identified by forest
//! nodes: a forest node by its id, a chord midpoint by its chord's two ends, a face centroid by
//! its face's three corners. So a node that survives an adapt keeps its positions and its data
//! bit for bit, whatever happened elsewhere.
//!
//! A node that appears gets, in this order:
//! 1. the values of a node that disappeared at the same point in the same adapt (a forest
//!    midpoint that replaces a chord midpoint when the chord is bisected, and back);
//! 2. the values of a node that disappeared at the same point in the previous adapt, if the
//!    nodes defining the point still have the values they had then (so coarsening with the
//!    marks of a refinement gives back the mesh and data bit for bit);
//! 3. otherwise the mean of its defining nodes (an edge's two ends, a face's three corners):
//!    the P1 value at its position in its forest leaf, exact for P1 data on the forest's mesh.
//!    Positions follow the same rule, except a new boundary node: its meccano position is the
//!    mean of its edge's ends' (a point of the same cube face) and its position in the solid
//!    is Pi of that, on the input surface.
//!
//! On a surface mesh the new nodes then get a few SUS sweeps, and after a refinement the interior
//! old nodes around them too (their moves logged like a repair's, so a coarsening puts them
//! back). Then every tetrahedron is measured (exact orientation predicate); where one is inverted or
//! below `repair_q1`, SUS moves the nodes within a few rings of it (never the whole mesh),
//! boundary nodes sliding on the surface through Pi, the others fixed. Old nodes moved by such a
//! repair are remembered for one adapt: coarsening back restores them.
//!
//! The box ([`AdaptiveMesh::unit_box`]) is the same without a surface: an affine map of the
//! cube, no chord layer (its boundary is planar, so four boundary vertices do no harm).

use crate::param::boundary_map::BoundaryMap;
use super::chords::{chord_layer_with_boundary, Split};
use super::pipeline::{MeccanoChart, MeshOutput, SlideGuard};
use super::surface_map::SurfaceMap;
use crate::bisection::{Forest, ForestRaw, NodeHook, Polycube, NONE};
use crate::error::{MeccanoError, Result};
use crate::geometry::quality::{mesh_q1, mesh_quality};
use crate::geometry::{norm, sub, Point3};
use crate::sus::sweep::{untangle_and_smooth, BoundaryMode, SusOptions};
use std::collections::{HashMap, HashSet};
use std::time::Instant;

/// What an output node is, in forest node ids (chord ends and face corners sorted).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NodeKey {
    Forest(u32),
    Chord([u32; 2]),
    Face([u32; 3]),
}

impl NodeKey {
    /// As four integers (kind 0 forest / 1 chord / 2 face, then the ids, `NONE` padded).
    pub fn encode(self) -> [u32; 4] {
        match self {
            NodeKey::Forest(a) => [0, a, NONE, NONE],
            NodeKey::Chord([a, b]) => [1, a, b, NONE],
            NodeKey::Face([a, b, c]) => [2, a, b, c],
        }
    }
}

/// The adapt's smoothing revisits a node only if it or a neighbour moved by more than this
/// fraction of its mean edge in the previous sweep (SUS's own default is 1e-3).
const SMOOTH_WAKE_FRACTION: f64 = 1e-2;

/// Settings of the local repair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RepairOptions {
    /// A tetrahedron below this q1 (or inverted) after an adapt is repaired. Default: the
    /// initial mesh's minimum, so the minimum never falls below it where SUS can help.
    pub repair_q1: f64,
    /// Rings of nodes around the bad tetrahedra that SUS may move (their tetrahedra form the
    /// patch; all other nodes stay).
    pub rings: usize,
    /// Repair rounds, each with one ring more, while elements stay inverted or below `repair_q1`.
    pub rounds: usize,
    /// Smooth the new nodes of every adapt (a surface mesh only), before the repair.
    pub smooth_new: bool,
    /// With `smooth_new`, the interior old nodes within this many rings of the new ones move too
    /// (their moves are logged, so the coarsening that follows puts them back). This smoothing
    /// keeps `repair_q1` node by node (`SusOptions::keep_above`): no move pushes an element of
    /// a star at or above it below it, or makes a star already below it worse than its worst. Default 1: the bunny heat run's lowest
    /// mean q1 is 0.028 below the initial (0.045 with 0), and the 20-cycle bunny test keeps 0.95
    /// of the initial minimum (0.94 with 0; with the sweep-wide floor alone 1 ring gave 0.81).
    /// 2 rings: the coarsening's partial undo then leaves mixed stars (0.81).
    pub smooth_old_rings: usize,
    /// Sweeps of that smoothing (bunny run to t = 4, mean q1 drop / adapt seconds: 3 sweeps
    /// -0.033, 6 sweeps -0.028, 12 sweeps -0.026 at 1.5x the adapt time of 6).
    pub smooth_sweeps: usize,
    pub sus: SusOptions,
}

impl Default for RepairOptions {
    fn default() -> Self {
        RepairOptions { repair_q1: 0.0, rings: 2, rounds: 2, smooth_new: true, smooth_old_rings: 1, smooth_sweeps: 6, sus: SusOptions { max_sweeps: 12, stall_sweeps: 6, ..SusOptions::default() } }
    }
}

/// What one adapt did and how long each part took.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AdaptReport {
    pub created_nodes: usize,
    pub removed_nodes: usize,
    /// Appearing nodes that took back the values of a node at the same point.
    pub restored_nodes: usize,
    /// Tetrahedra found inverted / below `repair_q1` before the repair, and after it.
    pub bad_before: usize,
    pub bad_after: usize,
    pub inverted_after: usize,
    /// Nodes SUS was allowed to move, and tetrahedra in its patches.
    pub repair_nodes: usize,
    pub repair_tets: usize,
    pub seconds_forest: f64,
    pub seconds_layer: f64,
    pub seconds_transfer: f64,
    pub seconds_quality: f64,
    /// The new nodes' smoothing (a part of `seconds_repair`).
    pub seconds_smooth_new: f64,
    pub seconds_repair: f64,
    pub seconds_total: f64,
}

/// A node that disappeared, kept for one adapt.
#[derive(Debug, Clone, PartialEq)]
struct Retired {
    x: Point3,
    u: Point3,
    p: Point3,
    data: Vec<f64>,
    /// The defining nodes' positions and data just after the adapt that removed it.
    def_pos: Vec<[Point3; 3]>,
    def_data: Vec<f64>,
    data_dim: usize,
}

/// An old node that a repair moved: its key and positions (x, u, p) before and after.
#[derive(Debug, Clone, PartialEq)]
struct Moved {
    key: NodeKey,
    before: [Point3; 3],
    after: [Point3; 3],
}

#[derive(Debug, Clone, Default, PartialEq)]
struct Undo {
    retired: HashMap<NodeKey, Retired>,
    moved: Vec<Moved>,
    /// The adapt was a refinement (moved nodes are restored by the coarsening that follows).
    was_refine: bool,
}

/// The forest as it was before the adapt in progress, to put back if the adapt fails. Scratch
/// storage, not state: its allocation is reused from adapt to adapt, and it takes no part in
/// comparisons.
#[derive(Debug, Clone, Default)]
struct UndoForest(Option<Forest>);
impl PartialEq for UndoForest {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The adaptable mesh. Fields are the current state (fresh after every adapt).
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptiveMesh {
    forest: Forest,
    map: Option<SurfaceMap>,
    /// For the box: its corners (physical = lo + (hi - lo) * unit).
    frame: Option<(Point3, Point3)>,
    /// #P by 3 positions in the solid.
    pub points: Vec<Point3>,
    /// #P by 3 positions in the unit cube (boundary nodes exactly on their cube face).
    pub unit: Vec<Point3>,
    /// #P by 3 positions in the user's cube (the solid's units): the volume parameterization.
    pub parametric: Vec<Point3>,
    pub boundary: Vec<bool>,
    /// #T by 4 positively oriented.
    pub tets: Vec<[u32; 4]>,
    /// #T forest leaf of each tetrahedron.
    pub leaf_of_tet: Vec<u32>,
    pub keys: Vec<NodeKey>,
    /// #P the adapt that created each node (0: the initial mesh).
    pub born: Vec<u32>,
    pub generation: u32,
    pub diagonal: f64,
    pub options: RepairOptions,
    undo: Undo,
    before: UndoForest,
    /// #T q1 of each tetrahedron and whether it is inverted, as `mesh_q1` gives them: the next
    /// adapt measures only the tetrahedra that are not the same 4 nodes at the same positions.
    measured: Measured,
}

/// Per-tetrahedron q1 and inversion flag of the current mesh (a cache of `mesh_q1`: takes no
/// part in comparisons, it is a function of the points and tetrahedra).
#[derive(Debug, Clone, Default)]
struct Measured {
    q1: Vec<f64>,
    inverted: Vec<bool>,
}
impl PartialEq for Measured {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}
impl Measured {
    fn of(points: &[Point3], tets: &[[u32; 4]]) -> Measured {
        let (q1, inverted) = mesh_q1(points, tets);
        Measured { q1, inverted }
    }
}

/// Records the forest's node events in order.
#[derive(Default)]
struct Events {
    created: Vec<[u32; 3]>,
    removed: Vec<[u32; 3]>,
}
impl NodeHook for Events {
    fn created(&mut self, n: u32, a: u32, b: u32) {
        self.created.push([n, a, b]);
    }
    fn removed(&mut self, n: u32, a: u32, b: u32) {
        self.removed.push([n, a, b]);
    }
}

fn sorted2(a: u32, b: u32) -> [u32; 2] {
    [a.min(b), a.max(b)]
}

fn mean2(a: Point3, b: Point3) -> Point3 {
    [0, 1, 2].map(|k| 0.5 * (a[k] + b[k]))
}

fn mean3(a: Point3, b: Point3, c: Point3) -> Point3 {
    [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0)
}

/// Logs the old nodes (born at or before `generation`) that SUS moved: a node moved twice in one
/// adapt keeps its first position as `before` and its last as `after`.
fn log_moves(log: &mut HashMap<NodeKey, Moved>, original: HashMap<usize, [Point3; 3]>, v: &Values, born: &[u32], keys: &[NodeKey], generation: u32) {
    for (g, first) in original {
        if born[g] > generation {
            continue;
        }
        let after = [v.x[g], v.u[g], v.p[g]];
        log.entry(keys[g]).and_modify(|m| m.after = after).or_insert(Moved { key: keys[g], before: first, after });
    }
}

/// A point's coordinates as bits (equal bits: the same measure, bit for bit).
fn bits(p: Point3) -> [u64; 3] {
    p.map(f64::to_bits)
}

fn on_unit_cube_boundary(q: Point3) -> bool {
    q.iter().any(|&c| c == 0.0 || c == 1.0)
}

/// The output mesh of a forest: leaf mesh (plus chord layer when `layer`), node keys, leaves.
struct Layout {
    tets: Vec<[u32; 4]>,
    leaf_of_tet: Vec<u32>,
    keys: Vec<NodeKey>,
    /// Forest node id -> output index (`NONE` for removed nodes).
    index_of_forest: Vec<u32>,
    n_forest_nodes: usize,
}

fn layout(forest: &Forest, layer: bool) -> Layout {
    let leaves = forest.leaf_mesh();
    let mut index_of_forest = vec![NONE; forest.n_node_slots()];
    for (i, &n) in leaves.node_ids.iter().enumerate() {
        index_of_forest[n as usize] = i as u32;
    }
    let n_forest_nodes = leaves.node_ids.len();
    let mut keys: Vec<NodeKey> = leaves.node_ids.iter().map(|&n| NodeKey::Forest(n)).collect();
    if !layer {
        let leaf_of_tet = leaves.leaf_ids.clone();
        return Layout { tets: leaves.tets, leaf_of_tet, keys, index_of_forest, n_forest_nodes };
    }
    // The leaf mesh's boundary faces are the forest's faces without a neighbour.
    let bfaces: Vec<[u32; 3]> = forest.boundary_faces().iter().map(|f| f.nodes.map(|n| index_of_forest[n as usize])).collect();
    let l = chord_layer_with_boundary(&leaves.points, &leaves.tets, &bfaces);
    let id = |i: u32| leaves.node_ids[i as usize];
    for s in &l.splits {
        keys.push(match *s {
            Split::Edge { ends: [a, b], .. } => NodeKey::Chord(sorted2(id(a), id(b))),
            Split::Face { corners, .. } => {
                let mut c = corners.map(id);
                c.sort_unstable();
                NodeKey::Face(c)
            }
        });
    }
    let leaf_of_tet = l.leaf_of_tet.iter().map(|&i| leaves.leaf_ids[i as usize]).collect();
    Layout { tets: l.tets, leaf_of_tet, keys, index_of_forest, n_forest_nodes }
}

/// Per-node values being assembled for the new mesh.
struct Values {
    x: Vec<Point3>,
    u: Vec<Point3>,
    p: Vec<Point3>,
    data: Vec<f64>,
    k: usize,
}
impl Values {
    fn copy_from(&mut self, to: usize, x: Point3, u: Point3, p: Point3, d: &[f64]) {
        self.x[to] = x;
        self.u[to] = u;
        self.p[to] = p;
        self.data[to * self.k..(to + 1) * self.k].copy_from_slice(d);
    }
    fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.k..(i + 1) * self.k]
    }
}

impl AdaptiveMesh {
    /// The box [lo, hi]: the Kuhn mesh of the unit cube (6 tetrahedra) after `level` uniform
    /// bisections, mapped affinely. Errors: lo not below hi on every axis, non-finite corners.
    pub fn unit_box(lo: Point3, hi: Point3, level: u32) -> Result<AdaptiveMesh> {
        if !(0..3).all(|k| lo[k].is_finite() && hi[k].is_finite() && lo[k] < hi[k]) {
            return Err(MeccanoError::InvalidInput(format!("box corners must be finite with lo < hi on every axis, got lo {lo:?}, hi {hi:?}")));
        }
        if level > 30 {
            return Err(MeccanoError::InvalidInput(format!("box level {level} is too deep (at most 30: 2^10 cubes a side)")));
        }
        let mut forest = Polycube::new(&[[0, 0, 0]])?.forest();
        let all = forest.leaves();
        forest.refine_times(&all, level, &mut ())?;
        let lay = layout(&forest, false);
        let leaves = forest.leaf_mesh();
        let unit = leaves.points.clone();
        let to_box = |q: Point3| [0, 1, 2].map(|k| lo[k] + (hi[k] - lo[k]) * q[k]);
        let points: Vec<Point3> = unit.iter().map(|&q| to_box(q)).collect();
        let boundary = unit.iter().map(|&q| on_unit_cube_boundary(q)).collect();
        let diagonal = norm(sub(hi, lo));
        let n = points.len();
        let mut m = AdaptiveMesh {
            forest,
            map: None,
            frame: Some((lo, hi)),
            parametric: points.clone(),
            points,
            unit,
            boundary,
            tets: lay.tets,
            leaf_of_tet: lay.leaf_of_tet,
            keys: lay.keys,
            born: vec![0; n],
            generation: 0,
            diagonal,
            options: RepairOptions::default(),
            undo: Undo::default(),
            before: UndoForest::default(),
            measured: Measured::default(),
        };
        // An affine image of Kossaczky bisection: the shapes repeat every 3 levels (no repair;
        // nothing can invert).
        m.options.repair_q1 = 0.0;
        m.measured = Measured::of(&m.points, &m.tets);
        Ok(m)
    }

    /// The adaptable mesh of a pipeline run from a surface ([`super::pipeline::mesh_surface`]),
    /// taking the output's forest and arrays rather than copying them (a copy of the forest
    /// was the largest block alive at the end of a large run).
    /// Errors: an output without its map, or whose tetrahedra are not the forest's leaf mesh
    /// plus chord layer (a pipeline that changed the layer without this module).
    pub fn from_pipeline(out: MeshOutput) -> Result<AdaptiveMesh> {
        let map = out.surface_map.ok_or_else(|| MeccanoError::InvalidInput("the mesher's output has no surface map to adapt with (mesh_solid's caller owns its map)".into()))?;
        let lay = layout(&out.forest, true);
        if lay.tets != out.tets || lay.keys.len() != out.points.len() {
            return Err(MeccanoError::InvalidInput("the mesher's tetrahedra are not its forest's leaf mesh with the chord layer".into()));
        }
        drop(out.tets);
        let (origin, edge) = map.cube();
        let unit: Vec<Point3> = (0..out.points.len())
            .map(|i| if out.boundary[i] { out.unit[i] } else { [0, 1, 2].map(|k| (out.parametric[i][k] - origin[k]) / edge) })
            .collect();
        drop(out.unit);
        let n = out.points.len();
        let mut m = AdaptiveMesh {
            forest: out.forest,
            map: Some(map),
            frame: None,
            points: out.points,
            unit,
            parametric: out.parametric,
            boundary: out.boundary,
            tets: lay.tets,
            leaf_of_tet: lay.leaf_of_tet,
            keys: lay.keys,
            born: vec![0; n],
            generation: 0,
            diagonal: out.diagonal,
            options: RepairOptions::default(),
            undo: Undo::default(),
            before: UndoForest::default(),
            measured: Measured::default(),
        };
        m.options.repair_q1 = m.min_q1();
        m.measured = Measured::of(&m.points, &m.tets);
        Ok(m)
    }

    pub fn forest(&self) -> &Forest {
        &self.forest
    }
    pub fn surface_map(&self) -> Option<&SurfaceMap> {
        self.map.as_ref()
    }
    pub fn frame(&self) -> Option<(Point3, Point3)> {
        self.frame
    }
    /// #T bisection level of each tetrahedron's leaf.
    pub fn levels(&self) -> Vec<u8> {
        self.leaf_of_tet.iter().map(|&l| self.forest.level(l)).collect()
    }
    /// #T for each tetrahedron, the generations between its leaf and its nearest ancestor (or
    /// itself) among `leaves` (forest element ids, e.g. an earlier `leaf_of_tet`); 0 when it
    /// has none. As coarsening marks, these take the mesh back to those leaves where the
    /// patches allow.
    pub fn generations_below(&self, leaves: &[u32]) -> Vec<u32> {
        let set: HashSet<u32> = leaves.iter().copied().collect();
        self.leaf_of_tet
            .iter()
            .map(|&l| {
                let mut e = l;
                let mut g = 0;
                loop {
                    if set.contains(&e) {
                        return g;
                    }
                    match self.forest.parent(e) {
                        Some(p) => {
                            e = p;
                            g += 1;
                        }
                        None => return 0,
                    }
                }
            })
            .collect()
    }

    /// Smallest q1 (0 if any element is inverted).
    pub fn min_q1(&self) -> f64 {
        let (q, inv) = mesh_quality(&self.points, &self.tets);
        if inv.iter().any(|&b| b) {
            return 0.0;
        }
        q.iter().map(|q| q.q1).fold(f64::INFINITY, f64::min)
    }

    fn check_marks(&self, marks: &[u32], what: &str) -> Result<()> {
        if marks.len() != self.tets.len() {
            return Err(MeccanoError::BadShape { what: "marks", expected: format!("one {what} count per tetrahedron ({})", self.tets.len()), got: format!("{}", marks.len()) });
        }
        Ok(())
    }

    fn check_data(&self, data: Option<(&[f64], usize)>) -> Result<()> {
        if let Some((d, k)) = data {
            if k == 0 || d.len() != k * self.points.len() {
                return Err(MeccanoError::BadShape { what: "data", expected: format!("{} rows (one per node) of {k} values", self.points.len()), got: format!("{} values", d.len()) });
            }
        }
        Ok(())
    }

    /// Bisects each tetrahedron's leaf `marks[t]` times (the largest mark over the tetrahedra
    /// of a leaf), plus what conformity needs. `data`: per-node values (`k` per node, row
    /// major), interpolated onto the new mesh and returned. Errors (nothing changed): marks or
    /// data of the wrong length, a leaf that would pass the forest's maximum level.
    pub fn refine(&mut self, marks: &[u32], data: Option<(&[f64], usize)>) -> Result<(Option<Vec<f64>>, AdaptReport)> {
        self.check_marks(marks, "bisection")?;
        self.check_data(data)?;
        let t0 = Instant::now();
        let mut leaf_mark: HashMap<u32, u32> = HashMap::new();
        for (t, &m) in marks.iter().enumerate() {
            if m > 0 {
                let e = leaf_mark.entry(self.leaf_of_tet[t]).or_insert(0);
                *e = (*e).max(m);
            }
        }
        let deepest = leaf_mark.iter().map(|(&l, &m)| self.forest.level(l) as u32 + m).max().unwrap_or(0);
        if deepest > crate::bisection::MAX_LEVEL as u32 {
            return Err(MeccanoError::InvalidInput(format!("marks would bisect a leaf to level {deepest}, beyond the forest's maximum {}", crate::bisection::MAX_LEVEL)));
        }
        let mut roots: Vec<(u32, u32)> = leaf_mark.into_iter().collect();
        roots.sort_unstable();
        let rounds = roots.iter().map(|r| r.1).max().unwrap_or(0);
        self.keep_forest();
        let mut events = Events::default();
        let mut current: Vec<u32> = roots.iter().map(|r| r.0).collect();
        for r in 1..=rounds {
            self.forest.refine_with(&current, &mut events)?;
            current = roots.iter().filter(|x| x.1 > r).flat_map(|x| self.forest.leaf_descendants(x.0)).collect();
        }
        let seconds_forest = t0.elapsed().as_secs_f64();
        self.rebuild_or_restore(events, data, true, seconds_forest, t0)
    }

    /// Lets each tetrahedron's leaf be coarsened by up to `marks[t]` generations (the
    /// smallest mark over the tetrahedra of a leaf); a pair of siblings merges only when its
    /// whole coarsening patch allows it. `data` is restricted (kept nodes keep their values).
    pub fn coarsen(&mut self, marks: &[u32], data: Option<(&[f64], usize)>) -> Result<(Option<Vec<f64>>, AdaptReport)> {
        self.check_marks(marks, "coarsening")?;
        self.check_data(data)?;
        let t0 = Instant::now();
        // The smallest mark over each leaf's tetrahedra, by leaf id (a hashed map over every
        // tetrahedron took most of the forest's time).
        let mut leaf_mark = vec![u32::MAX; self.forest.n_element_slots()];
        for (t, &m) in marks.iter().enumerate() {
            let e = &mut leaf_mark[self.leaf_of_tet[t] as usize];
            *e = (*e).min(m);
        }
        let marked: Vec<(u32, u8)> = leaf_mark.iter().enumerate().filter(|x| *x.1 != u32::MAX && *x.1 > 0).map(|(l, &m)| (l as u32, m.min(255) as u8)).collect();
        self.keep_forest();
        let mut events = Events::default();
        self.forest.coarsen_each(&marked, &mut events)?;
        let seconds_forest = t0.elapsed().as_secs_f64();
        self.rebuild_or_restore(events, data, false, seconds_forest, t0)
    }

    /// [`Self::rebuild`], or, if the repair leaves an element inverted, the forest as it was
    /// and a typed error: an adapt never hands back an invalid mesh (nothing else of the mesh
    /// is changed before the rebuild succeeds).
    /// Copies the forest into the undo storage (reusing its allocation).
    fn keep_forest(&mut self) {
        match &mut self.before.0 {
            Some(f) => f.clone_from(&self.forest),
            None => self.before.0 = Some(self.forest.clone()),
        }
    }

    fn rebuild_or_restore(&mut self, ev: Events, data: Option<(&[f64], usize)>, refining: bool, seconds_forest: f64, t0: Instant) -> Result<(Option<Vec<f64>>, AdaptReport)> {
        match self.rebuild(ev, data, refining, seconds_forest, t0) {
            Ok(r) => Ok(r),
            Err(e) => {
                if let Some(f) = self.before.0.as_mut() {
                    std::mem::swap(&mut self.forest, f);
                }
                Err(e)
            }
        }
    }

    /// The new output mesh after the forest changed, with every node's values.
    fn rebuild(&mut self, ev: Events, data: Option<(&[f64], usize)>, refining: bool, seconds_forest: f64, t0: Instant) -> Result<(Option<Vec<f64>>, AdaptReport)> {
        let mut rep = AdaptReport { seconds_forest, created_nodes: ev.created.len(), removed_nodes: ev.removed.len(), ..Default::default() };
        let t = Instant::now();
        let lay = layout(&self.forest, self.map.is_some());
        rep.seconds_layer = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let n = lay.keys.len();
        let k = data.map_or(0, |d| d.1);
        let old_data: &[f64] = data.map_or(&[], |d| d.0);
        let old_row = |i: usize| &old_data[i * k..(i + 1) * k];
        // Old nodes by key.
        let mut old_forest = vec![NONE; self.forest.n_node_slots().max(self.keys.len())];
        let mut old_layer: HashMap<NodeKey, u32> = HashMap::new();
        for (i, key) in self.keys.iter().enumerate() {
            match *key {
                NodeKey::Forest(id) => {
                    if (id as usize) >= old_forest.len() {
                        old_forest.resize(id as usize + 1, NONE);
                    }
                    old_forest[id as usize] = i as u32;
                }
                other => {
                    old_layer.insert(other, i as u32);
                }
            }
        }
        let new_layer: HashSet<NodeKey> = lay.keys[lay.n_forest_nodes..].iter().copied().collect();
        // Nodes that disappear in this adapt, by the point they sat at.
        let mut gone: HashMap<NodeKey, u32> = HashMap::new();
        for &[m, a, b] in &ev.removed {
            gone.insert(NodeKey::Chord(sorted2(a, b)), old_forest[m as usize]);
        }
        for (key, &i) in &old_layer {
            if !new_layer.contains(key) {
                gone.insert(*key, i);
            }
        }
        let mut v = Values { x: vec![[0.0; 3]; n], u: vec![[0.0; 3]; n], p: vec![[0.0; 3]; n], data: vec![0.0; n * k], k };
        let mut born = vec![self.generation + 1; n];
        let mut boundary = vec![false; n];
        let mut restored = vec![false; n];
        // The old mesh's index of each new node that keeps its old values (NONE otherwise).
        let mut old_of_new = vec![NONE; n];
        let created: HashSet<u32> = ev.created.iter().map(|c| c[0]).collect();
        // Surviving forest nodes.
        for (i, key) in lay.keys[..lay.n_forest_nodes].iter().enumerate() {
            let NodeKey::Forest(id) = *key else { unreachable!() };
            boundary[i] = on_unit_cube_boundary(self.forest.node_coords(id));
            if created.contains(&id) {
                continue;
            }
            let o = old_forest[id as usize] as usize;
            v.copy_from(i, self.points[o], self.unit[o], self.parametric[o], if k > 0 { old_row(o) } else { &[] });
            born[i] = self.born[o];
            old_of_new[i] = o as u32;
        }
        let prev = std::mem::take(&mut self.undo);
        let frame = self.frame;
        let map = self.map.as_ref();
        // Restores an appearing node at `key` from a node gone at the same point; true if done.
        let restore = |v: &mut Values, i: usize, key: NodeKey, defs: &[usize], rep: &mut AdaptReport| -> bool {
            if let Some(&o) = gone.get(&key) {
                let o = o as usize;
                v.copy_from(i, self.points[o], self.unit[o], self.parametric[o], if k > 0 { old_row(o) } else { &[] });
                rep.restored_nodes += 1;
                return true;
            }
            if let Some(r) = prev.retired.get(&key) {
                let pos_same = defs.iter().zip(&r.def_pos).all(|(&d, pos)| [v.x[d], v.u[d], v.p[d]] == *pos);
                if pos_same {
                    v.x[i] = r.x;
                    v.u[i] = r.u;
                    v.p[i] = r.p;
                    let data_same = r.data_dim == k && defs.iter().enumerate().all(|(j, &d)| v.row(d) == &r.def_data[j * k..(j + 1) * k]);
                    if data_same {
                        v.data[i * k..(i + 1) * k].copy_from_slice(&r.data);
                    } else {
                        for c in 0..k {
                            v.data[i * k + c] = defs.iter().map(|&d| v.data[d * k + c]).sum::<f64>() / defs.len() as f64;
                        }
                    }
                    rep.restored_nodes += 1;
                    return true;
                }
            }
            false
        };
        // Created forest nodes, in creation order (their edge's ends are older).
        for &[m, a, b] in &ev.created {
            let i = lay.index_of_forest[m as usize] as usize;
            let (ia, ib) = (lay.index_of_forest[a as usize] as usize, lay.index_of_forest[b as usize] as usize);
            if restore(&mut v, i, NodeKey::Chord(sorted2(a, b)), &[ia, ib], &mut rep) {
                restored[i] = true;
                continue;
            }
            v.u[i] = mean2(v.u[ia], v.u[ib]);
            v.p[i] = mean2(v.p[ia], v.p[ib]);
            for c in 0..k {
                v.data[i * k + c] = 0.5 * (v.data[ia * k + c] + v.data[ib * k + c]);
            }
            v.x[i] = match (boundary[i], map, frame) {
                (true, Some(map), _) => map.map_point(v.u[i])?,
                (_, _, Some((lo, hi))) => [0, 1, 2].map(|c| lo[c] + (hi[c] - lo[c]) * v.u[i][c]),
                _ => mean2(v.x[ia], v.x[ib]),
            };
            if boundary[i] && map.is_some() {
                v.p[i] = map.unwrap().unit_to_user(v.u[i]);
            }
        }
        // Chord-layer nodes.
        for i in lay.n_forest_nodes..n {
            let key = lay.keys[i];
            if let Some(&o) = old_layer.get(&key) {
                let o = o as usize;
                v.copy_from(i, self.points[o], self.unit[o], self.parametric[o], if k > 0 { old_row(o) } else { &[] });
                born[i] = self.born[o];
                old_of_new[i] = o as u32;
                continue;
            }
            let defs: Vec<usize> = match key {
                NodeKey::Chord(e) => e.iter().map(|&f| lay.index_of_forest[f as usize] as usize).collect(),
                NodeKey::Face(e) => e.iter().map(|&f| lay.index_of_forest[f as usize] as usize).collect(),
                NodeKey::Forest(_) => unreachable!(),
            };
            if restore(&mut v, i, key, &defs, &mut rep) {
                restored[i] = true;
                continue;
            }
            let w = 1.0 / defs.len() as f64;
            let avg = |a: &[Point3]| -> Point3 {
                if defs.len() == 2 {
                    mean2(a[defs[0]], a[defs[1]])
                } else {
                    mean3(a[defs[0]], a[defs[1]], a[defs[2]])
                }
            };
            v.x[i] = avg(&v.x);
            v.u[i] = avg(&v.u);
            v.p[i] = avg(&v.p);
            for c in 0..k {
                v.data[i * k + c] = defs.iter().map(|&d| v.data[d * k + c]).sum::<f64>() * w;
            }
        }
        // Undo of the previous refinement's repair moves, when coarsening away from it.
        if !refining && prev.was_refine && !prev.moved.is_empty() {
            let mut near_prev_new = vec![false; n];
            for t in &lay.tets {
                if t.iter().any(|&x| born[x as usize] == self.generation) {
                    t.iter().for_each(|&x| near_prev_new[x as usize] = true);
                }
            }
            let layer_index: HashMap<NodeKey, usize> = lay.keys.iter().enumerate().skip(lay.n_forest_nodes).map(|(i, &k2)| (k2, i)).collect();
            let index_of = |key: NodeKey| -> Option<usize> {
                match key {
                    NodeKey::Forest(id) => lay.index_of_forest.get(id as usize).copied().filter(|&i| i != NONE).map(|i| i as usize),
                    other => layer_index.get(&other).copied(),
                }
            };
            for mv in &prev.moved {
                if let Some(i) = index_of(mv.key) {
                    if !near_prev_new[i] && [v.x[i], v.u[i], v.p[i]] == mv.after {
                        [v.x[i], v.u[i], v.p[i]] = mv.before;
                    }
                }
            }
        }
        rep.seconds_transfer = t.elapsed().as_secs_f64();

        // Quality, and the local repair where needed.
        let t = Instant::now();
        let (q, inv) = self.measure_changed(&v.x, &lay, &old_of_new);
        let bad: Vec<u32> = (0..lay.tets.len()).filter(|&e| inv[e] || q[e] < self.options.repair_q1).map(|e| e as u32).collect();
        rep.bad_before = bad.len();
        let x_measured = v.x.clone();
        rep.seconds_quality = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let mut moved_log: HashMap<NodeKey, Moved> = HashMap::new();
        let mut bad = bad;
        if self.options.smooth_new && self.map.is_some() {
            // The new nodes, a few sweeps: Pi puts new boundary nodes where the surface curves
            // away from the parent's plane, and bisection's children of a distorted element are
            // worse than it. The old nodes around them move too (logged for the undo): new nodes
            // alone cannot lift a refined zone whose old nodes stay where the coarse mesh had them.
            // Each move keeps repair_q1 in its own star: the patch's floor alone let an old
            // element fall to the worst new child's quality.
            let new_only: Vec<bool> = (0..n).map(|x| born[x] > self.generation && !restored[x]).collect();
            let mut movable = new_only.clone();
            // Only a refinement moves old nodes: a coarsening puts the last refinement's moves back.
            let old_rings = if refining { self.options.smooth_old_rings } else { 0 };
            for _ in 0..old_rings {
                let near: Vec<bool> = {
                    let mut near = vec![false; n];
                    for t in &lay.tets {
                        if t.iter().any(|&x| movable[x as usize]) {
                            t.iter().for_each(|&x| near[x as usize] = true);
                        }
                    }
                    near
                };
                (0..n).for_each(|x| movable[x] = movable[x] || (near[x] && born[x] <= self.generation && !boundary[x]));
            }
            let fresh: Vec<u32> = (0..lay.tets.len()).filter(|&e| lay.tets[e].iter().any(|&x| movable[x as usize])).map(|e| e as u32).collect();
            let smooth_sus = SusOptions { max_sweeps: self.options.smooth_sweeps, keep_above: Some(self.options.repair_q1), wake_fraction: SMOOTH_WAKE_FRACTION, ..self.options.sus };
            if !fresh.is_empty() {
                let ts = Instant::now();
                let (_, original, _, _, left) = self.repair_nodes(&mut v, &lay.tets, &boundary, &fresh, Some(&movable), 0, 1, &bad, &smooth_sus)?;
                log_moves(&mut moved_log, original, &v, &born, &lay.keys, self.generation);
                bad = left;
                rep.seconds_smooth_new = ts.elapsed().as_secs_f64();
            }
        }
        if !bad.is_empty() {
            let (mut bad_after, mut inverted_after, nodes, tets) = self.repair(&mut v, &lay.tets, &boundary, &bad, &born, &lay.keys, &mut moved_log)?;
            if inverted_after > 0 {
                // Still inverted: once more, on wider patches around what is left.
                let (q, inv) = mesh_q1(&v.x, &lay.tets);
                let left: Vec<u32> = (0..lay.tets.len()).filter(|&e| inv[e] || q[e] < self.options.repair_q1).map(|e| e as u32).collect();
                let ((b, i), original, _, _, _) = self.repair_nodes(&mut v, &lay.tets, &boundary, &left, None, self.options.rings + 3, 3, &left, &self.options.sus)?;
                log_moves(&mut moved_log, original, &v, &born, &lay.keys, self.generation);
                (bad_after, inverted_after) = (b, i);
            }
            if inverted_after > 0 {
                return Err(MeccanoError::UntanglingFailed {
                    inverted: inverted_after,
                    tets: lay.tets.len(),
                    why: format!("the local repair after this {} left them inverted; the mesh is unchanged", if refining { "refinement" } else { "coarsening" }),
                });
            }
            rep.bad_after = bad_after;
            rep.inverted_after = inverted_after;
            rep.repair_nodes = nodes;
            rep.repair_tets = tets;
        }
        rep.seconds_repair = t.elapsed().as_secs_f64();

        // What the next adapt may restore.
        let mut retired = HashMap::new();
        for (&key, &o) in &gone {
            let o = o as usize;
            let defs: Option<Vec<usize>> = match key {
                NodeKey::Chord(e) => e.iter().map(|&f| lay.index_of_forest.get(f as usize).copied().filter(|&i| i != NONE).map(|i| i as usize)).collect(),
                NodeKey::Face(e) => e.iter().map(|&f| lay.index_of_forest.get(f as usize).copied().filter(|&i| i != NONE).map(|i| i as usize)).collect(),
                NodeKey::Forest(_) => None,
            };
            let Some(defs) = defs else { continue };
            retired.insert(
                key,
                Retired {
                    x: self.points[o],
                    u: self.unit[o],
                    p: self.parametric[o],
                    data: if k > 0 { old_row(o).to_vec() } else { Vec::new() },
                    def_pos: defs.iter().map(|&d| [v.x[d], v.u[d], v.p[d]]).collect(),
                    def_data: defs.iter().flat_map(|&d| v.row(d).to_vec()).collect(),
                    data_dim: k,
                },
            );
        }
        let mut moved: Vec<Moved> = moved_log.into_values().collect();
        moved.sort_by(|a, b| a.key.cmp(&b.key));
        self.undo = Undo { retired, moved, was_refine: refining };
        // The smoothing and the repair moved some nodes after the measure: measure their
        // tetrahedra again, so the cache holds the final mesh's values.
        let t = Instant::now();
        let (mut q, mut inv) = (q, inv);
        let again: Vec<usize> = (0..lay.tets.len()).filter(|&e| lay.tets[e].iter().any(|&x| bits(v.x[x as usize]) != bits(x_measured[x as usize]))).collect();
        let (q2, inv2) = mesh_q1(&v.x, &again.iter().map(|&e| lay.tets[e]).collect::<Vec<_>>());
        for (j, &e) in again.iter().enumerate() {
            q[e] = q2[j];
            inv[e] = inv2[j];
        }
        self.measured = Measured { q1: q, inverted: inv };
        rep.seconds_quality += t.elapsed().as_secs_f64();
        self.points = v.x;
        self.unit = v.u;
        self.parametric = v.p;
        self.boundary = boundary;
        self.tets = lay.tets;
        self.leaf_of_tet = lay.leaf_of_tet;
        self.keys = lay.keys;
        self.born = born;
        self.generation += 1;
        rep.seconds_total = t0.elapsed().as_secs_f64();
        Ok((data.map(|_| v.data), rep))
    }

    /// q1 and inversion of every tetrahedron of the new layout `lay` at positions `x`: the
    /// values of the old mesh's tetrahedron where it is the same one (the only tetrahedron of the
    /// same forest leaf, before and after, with the same nodes in the same order at the same
    /// positions; `old_of_new` gives each new node's old index), measured otherwise. The
    /// result is what `mesh_q1` gives, bit for bit.
    fn measure_changed(&self, x: &[Point3], lay: &Layout, old_of_new: &[u32]) -> (Vec<f64>, Vec<bool>) {
        let slots = self.forest.n_element_slots().max(self.leaf_of_tet.iter().chain(&lay.leaf_of_tet).map(|&l| l as usize + 1).max().unwrap_or(0));
        // Per leaf: its old tetrahedron if it had exactly one, and its count in the new layout.
        let mut old_tet = vec![NONE; slots];
        let mut old_count = vec![0u8; slots];
        for (o, &l) in self.leaf_of_tet.iter().enumerate() {
            old_tet[l as usize] = o as u32;
            old_count[l as usize] = old_count[l as usize].saturating_add(1);
        }
        let mut new_count = vec![0u8; slots];
        lay.leaf_of_tet.iter().for_each(|&l| new_count[l as usize] = new_count[l as usize].saturating_add(1));
        let have_cache = self.measured.q1.len() == self.tets.len();
        let same = |e: usize| -> Option<usize> {
            let l = lay.leaf_of_tet[e] as usize;
            if !have_cache || old_count[l] != 1 || new_count[l] != 1 {
                return None;
            }
            let o = old_tet[l] as usize;
            let old = self.tets[o];
            for (j, &i) in lay.tets[e].iter().enumerate() {
                let oi = old_of_new[i as usize];
                if oi == NONE || oi != old[j] || bits(x[i as usize]) != bits(self.points[oi as usize]) {
                    return None;
                }
            }
            Some(o)
        };
        let reuse: Vec<Option<usize>> = (0..lay.tets.len()).map(same).collect();
        let fresh: Vec<usize> = (0..lay.tets.len()).filter(|&e| reuse[e].is_none()).collect();
        let (qf, invf) = mesh_q1(x, &fresh.iter().map(|&e| lay.tets[e]).collect::<Vec<_>>());
        let mut q = vec![0.0; lay.tets.len()];
        let mut inv = vec![false; lay.tets.len()];
        for (e, r) in reuse.iter().enumerate() {
            if let Some(o) = *r {
                q[e] = self.measured.q1[o];
                inv[e] = self.measured.inverted[o];
            }
        }
        for (j, &e) in fresh.iter().enumerate() {
            q[e] = qf[j];
            inv[e] = invf[j];
        }
        (q, inv)
    }

    /// SUS on the patches around the bad tetrahedra. Returns (bad left, inverted left, nodes
    /// allowed to move, patch tetrahedra) and logs the old nodes it moved.
    #[allow(clippy::too_many_arguments)]
    fn repair(&self, v: &mut Values, tets: &[[u32; 4]], boundary: &[bool], bad: &[u32], born: &[u32], keys: &[NodeKey], moved_log: &mut HashMap<NodeKey, Moved>) -> Result<(usize, usize, usize, usize)> {
        let (left, original, nodes, patch, _) = self.repair_nodes(v, tets, boundary, bad, None, self.options.rings, self.options.rounds.max(1), bad, &self.options.sus)?;
        log_moves(moved_log, original, v, born, keys, self.generation);
        Ok((left.0, left.1, nodes, patch))
    }

    /// SUS on the nodes within `rings` rings of the `bad` tetrahedra (only those with
    /// `only[node]`, when given), `rounds` times with one ring more while some stay bad.
    /// `all_bad`: every tetrahedron inverted or below `repair_q1` now (a superset of `bad`);
    /// only the patches' tetrahedra change, so only they are measured again. Returns ((bad,
    /// inverted) left, the moved nodes' first positions, movable nodes, patch tetrahedra, the
    /// bad tetrahedra left).
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    fn repair_nodes(&self, v: &mut Values, tets: &[[u32; 4]], boundary: &[bool], bad: &[u32], only: Option<&[bool]>, rings: usize, rounds: usize, all_bad: &[u32], sus: &SusOptions) -> Result<((usize, usize), HashMap<usize, [Point3; 3]>, usize, usize, Vec<u32>)> {
        let n = v.x.len();
        // Node -> tetrahedra (CSR).
        let mut start = vec![0u32; n + 1];
        for t in tets {
            t.iter().for_each(|&x| start[x as usize + 1] += 1);
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut around = vec![0u32; start[n] as usize];
        for (e, t) in tets.iter().enumerate() {
            for &x in t {
                around[fill[x as usize] as usize] = e as u32;
                fill[x as usize] += 1;
            }
        }
        let tets_of = |x: usize| &around[start[x] as usize..start[x + 1] as usize];
        let original: HashMap<usize, [Point3; 3]> = HashMap::new();
        let mut original = original;
        let mut bad: Vec<u32> = bad.to_vec();
        // Every bad tetrahedron (patch or not) and which of them are inverted.
        let mut is_bad = vec![false; tets.len()];
        all_bad.iter().for_each(|&e| is_bad[e as usize] = true);
        let mut is_inv = vec![false; tets.len()];
        let (_, inv0) = mesh_q1(&v.x, &all_bad.iter().map(|&e| tets[e as usize]).collect::<Vec<_>>());
        all_bad.iter().zip(inv0).for_each(|(&e, i)| is_inv[e as usize] = i);
        let (mut total_nodes, mut total_tets) = (0, 0);
        let mut left = (bad.len(), 0);
        for round in 0..rounds {
            // Movable nodes: the bad tetrahedra's vertices and `rings` (+ round) rings more.
            let mut movable = vec![false; n];
            let mut frontier: Vec<u32> = bad.iter().flat_map(|&e| tets[e as usize]).collect();
            frontier.sort_unstable();
            frontier.dedup();
            frontier.iter().for_each(|&x| movable[x as usize] = true);
            if let Some(only) = only {
                frontier.retain(|&x| only[x as usize]);
                (0..n).for_each(|x| movable[x] = movable[x] && only[x]);
            }
            for _ in 0..rings + round {
                let mut next = Vec::new();
                for &x in &frontier {
                    for &e in tets_of(x as usize) {
                        for &y in &tets[e as usize] {
                            if !movable[y as usize] {
                                movable[y as usize] = true;
                                next.push(y);
                            }
                        }
                    }
                }
                frontier = next;
            }
            // The patch: every tetrahedron around a movable node, in local numbering.
            let mut patch: Vec<u32> = (0..n).filter(|&x| movable[x]).flat_map(|x| tets_of(x).iter().copied()).collect();
            patch.sort_unstable();
            patch.dedup();
            let mut local = HashMap::new();
            let mut global = Vec::new();
            let local_tets: Vec<[u32; 4]> = patch
                .iter()
                .map(|&e| {
                    tets[e as usize].map(|x| {
                        *local.entry(x).or_insert_with(|| {
                            global.push(x as usize);
                            (global.len() - 1) as u32
                        })
                    })
                })
                .collect();
            let lx: Vec<Point3> = global.iter().map(|&g| v.x[g]).collect();
            let lu: Vec<Point3> = global.iter().map(|&g| v.u[g]).collect();
            let lb: Vec<bool> = global.iter().map(|&g| boundary[g]).collect();
            let fixed: Vec<bool> = global.iter().map(|&g| !movable[g]).collect();
            total_nodes += fixed.iter().filter(|&&f| !f).count();
            total_tets += patch.len();
            // Boundary nodes slide on the surface, keeping their triangles valid in the cube's
            // faces; where the chart refuses a node's own position (its cube-face star folded
            // by an earlier slide), the patch is smoothed with the boundary held instead.
            let sliding = self.map.as_ref().map(|map| MeccanoChart::new(map, &lu, &local_tets, &lb, SlideGuard::CubeFaces)).transpose()?;
            let mut outcome = match &sliding {
                Some(chart) => untangle_and_smooth(&lx, &local_tets, &fixed, BoundaryMode::Sliding(chart), sus).map(|o| {
                    let units: Vec<Point3> = (0..global.len() as u32).map(|l| chart.unit_of(l)).collect();
                    (o, Some(units))
                }),
                None => untangle_and_smooth(&lx, &local_tets, &fixed, BoundaryMode::Fixed, sus).map(|o| (o, None)),
            };
            if outcome.is_err() && sliding.is_some() {
                outcome = untangle_and_smooth(&lx, &local_tets, &fixed, BoundaryMode::Fixed, sus).map(|o| (o, None));
            }
            // A patch SUS refuses even so (mostly inverted) is left as it is, and counted.
            if let Ok((o, units)) = outcome {
                for (l, &g) in global.iter().enumerate() {
                    if fixed[l] || o.points[l] == v.x[g] {
                        continue;
                    }
                    original.entry(g).or_insert([v.x[g], v.u[g], v.p[g]]);
                    v.x[g] = o.points[l];
                    if let (Some(units), Some(map)) = (&units, &self.map) {
                        if boundary[g] && units[l] != v.u[g] {
                            v.u[g] = units[l];
                            v.p[g] = map.unit_to_user(units[l]);
                        }
                    }
                }
            }
            // Only the patch moved: measure it again.
            let (q, inv) = mesh_q1(&v.x, &patch.iter().map(|&e| tets[e as usize]).collect::<Vec<_>>());
            for (j, &e) in patch.iter().enumerate() {
                is_inv[e as usize] = inv[j];
                is_bad[e as usize] = inv[j] || q[j] < self.options.repair_q1;
            }
            bad = (0..tets.len()).filter(|&e| is_bad[e]).map(|e| e as u32).collect();
            left = (bad.len(), is_inv.iter().filter(|&&i| i).count());
            // Another round, one ring wider, while anything is still bad.
            if bad.is_empty() {
                break;
            }
        }
        Ok((left, original, total_nodes, total_tets, bad))
    }

    // ---- saving ----------------------------------------------------------------------------

    /// Everything loading needs, as plain arrays (see [`SavedMesh`]).
    pub fn to_saved(&self) -> SavedMesh {
        SavedMesh {
            forest: self.forest.to_raw(),
            map: self.map.clone(),
            frame: self.frame,
            points: self.points.clone(),
            unit: self.unit.clone(),
            parametric: self.parametric.clone(),
            keys: self.keys.iter().map(|k| k.encode()).collect(),
            born: self.born.clone(),
            generation: self.generation,
            diagonal: self.diagonal,
            repair_q1: self.options.repair_q1,
            rings: self.options.rings as u32,
        }
    }

    /// The mesh from saved arrays. Checks that the forest is consistent, that its leaf mesh
    /// (with the chord layer for a surface mesh) has exactly the saved nodes, in order, and that
    /// every array has one row per node. The undo memory of the last adapt is not saved.
    pub fn from_saved(s: SavedMesh) -> Result<AdaptiveMesh> {
        let bad = |m: String| MeccanoError::InvalidInput(format!("saved meccano mesh: {m}"));
        let forest = Forest::from_raw(s.forest).map_err(|e| bad(format!("forest: {e}")))?;
        if s.map.is_some() == s.frame.is_some() {
            return Err(bad("it must hold either a surface map or a box frame".into()));
        }
        let lay = layout(&forest, s.map.is_some());
        let n = lay.keys.len();
        let keys: Vec<[u32; 4]> = lay.keys.iter().map(|k| k.encode()).collect();
        if keys != s.keys {
            return Err(bad(format!("its forest gives {} nodes that are not the {} saved ones", n, s.keys.len())));
        }
        if [s.points.len(), s.unit.len(), s.parametric.len(), s.born.len()].iter().any(|&l| l != n) {
            return Err(bad(format!("node arrays must have {n} rows")));
        }
        let boundary = lay.keys.iter().map(|k| matches!(*k, NodeKey::Forest(id) if on_unit_cube_boundary(forest.node_coords(id)))).collect();
        let measured = Measured::of(&s.points, &lay.tets);
        Ok(AdaptiveMesh {
            forest,
            map: s.map,
            frame: s.frame,
            points: s.points,
            unit: s.unit,
            parametric: s.parametric,
            boundary,
            tets: lay.tets,
            leaf_of_tet: lay.leaf_of_tet,
            keys: lay.keys,
            born: s.born,
            generation: s.generation,
            diagonal: s.diagonal,
            options: RepairOptions { repair_q1: s.repair_q1, rings: s.rings as usize, ..RepairOptions::default() },
            undo: Undo::default(),
            before: UndoForest::default(),
            measured,
        })
    }
}

/// An adaptable mesh as plain arrays, for files.
#[derive(Debug, Clone, PartialEq)]
pub struct SavedMesh {
    pub forest: ForestRaw,
    pub map: Option<SurfaceMap>,
    pub frame: Option<(Point3, Point3)>,
    pub points: Vec<Point3>,
    pub unit: Vec<Point3>,
    pub parametric: Vec<Point3>,
    /// #P node keys ([`NodeKey::encode`]).
    pub keys: Vec<[u32; 4]>,
    pub born: Vec<u32>,
    pub generation: u32,
    pub diagonal: f64,
    pub repair_q1: f64,
    pub rings: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn linear(p: Point3) -> f64 {
        1.5 * p[0] - 2.0 * p[1] + 0.25 * p[2] + 3.0
    }

    #[test]
    fn box_refine_then_coarsen_is_the_identity_and_p1_data_is_exact() {
        let mut m = AdaptiveMesh::unit_box([-1.0, 0.0, 2.0], [0.0, 1.0, 3.0], 6).unwrap();
        let start = m.clone();
        let data: Vec<f64> = m.points.iter().map(|&p| linear(p)).collect();
        let marks: Vec<u32> = m.tets.iter().map(|t| {
            let c = mean3(m.points[t[0] as usize], m.points[t[1] as usize], m.points[t[2] as usize]);
            if norm(sub(c, [-0.8, 0.4, 2.2])) < 0.3 { 3 } else { 0 }
        }).collect();
        let (d1, r) = m.refine(&marks, Some((&data, 1))).unwrap();
        let d1 = d1.unwrap();
        assert!(r.created_nodes > 0);
        assert!(m.tets.len() > start.tets.len());
        for (i, &p) in m.points.iter().enumerate() {
            assert!((d1[i] - linear(p)).abs() < 1e-12, "node {i}: {} vs {} at {p:?} key {:?}", d1[i], linear(p), m.keys[i]);
        }
        let (q, inv) = mesh_quality(&m.points, &m.tets);
        assert!(!inv.iter().any(|&b| b));
        assert!(q.iter().all(|q| q.q1 > 0.7));
        let marks2: Vec<u32> = m.leaf_of_tet.iter().map(|&l| m.forest.level(l).saturating_sub(6) as u32).collect();
        let (d2, _) = m.coarsen(&marks2, Some((&d1, 1))).unwrap();
        assert_eq!(m.tets, start.tets);
        assert_eq!(m.points, start.points);
        assert_eq!(d2.unwrap(), data);
        assert_eq!(m.forest, start.forest);
    }

    fn assert_measured_is_mesh_q1(m: &AdaptiveMesh) {
        let (q, inv) = mesh_q1(&m.points, &m.tets);
        assert_eq!(m.measured.q1.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), q.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
        assert_eq!(m.measured.inverted, inv);
    }

    #[test]
    fn the_quality_kept_from_adapt_to_adapt_is_the_whole_mesh_measure_bit_for_bit() {
        // A repair threshold above the box's shapes: every adapt's repair moves nodes after the
        // measure, so the kept values must be those of the final positions.
        let mut m = AdaptiveMesh::unit_box([0.0; 3], [1.0, 2.0, 0.5], 6).unwrap();
        m.options.repair_q1 = 0.75;
        let near = |m: &AdaptiveMesh, c: Point3, r: f64| -> Vec<u32> {
            m.tets.iter().map(|t| if norm(sub(mean3(m.points[t[0] as usize], m.points[t[1] as usize], m.points[t[2] as usize]), c)) < r { 3 } else { 0 }).collect()
        };
        let (_, r) = m.refine(&near(&m, [0.3, 0.6, 0.2], 0.4), None).unwrap();
        assert!(r.repair_nodes > 0, "{r:?}");
        assert_measured_is_mesh_q1(&m);
        let (_, r) = m.refine(&near(&m, [0.6, 1.2, 0.3], 0.3), None).unwrap();
        assert!(r.created_nodes > 0);
        assert_measured_is_mesh_q1(&m);
        let marks: Vec<u32> = m.leaf_of_tet.iter().map(|&l| m.forest.level(l).saturating_sub(6) as u32).collect();
        let (_, r) = m.coarsen(&marks, None).unwrap();
        assert!(r.removed_nodes > 0);
        assert_measured_is_mesh_q1(&m);
    }
}
