//! The minimum s-t cut of a capacitated graph, for the graph cuts of the automatic polycube's
//! labelling (alpha-expansion, `python/meccano/polycube_label.py`).
//!
//! The maximum flow is Boykov and Kolmogorov's augmenting-path algorithm ("An experimental
//! comparison of min-cut/max-flow algorithms for energy minimization in vision", PAMI 2004),
//! written from the paper: two search trees grown from the terminals, augmentation along the
//! path where they meet, orphans re-adopted (by the paper's distance and time-stamp heuristic)
//! or freed. On the labelling's graphs (one node per triangle, an arc per mesh edge; the rocker
//! arm's 30 moves) it took a quarter of the CPU time of OR-Tools' push-relabel, which it replaced.
//!
//! Before the flow, nodes whose terminal preference outweighs their arcs are fixed to their side
//! (each such fixing holds in every minimum cut), and only the others are solved.
//!
//! The result is the source side of the minimum cut that the residual graph reaches from s: the
//! smallest source side, the same whatever maximum flow was found.

/// Parent of a node in its search tree.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Parent {
    /// In no tree.
    Free,
    /// A root: joined to its terminal.
    Terminal,
    /// Lost its parent arc in an augmentation; to be adopted or freed.
    Orphan,
    /// The arc from this node to its parent.
    Arc(u32),
}

struct Graph {
    first: Vec<u32>,
    next: Vec<u32>,
    head: Vec<u32>,
    /// Residual capacity of each arc; arc `a ^ 1` is its reverse.
    rcap: Vec<i64>,
    /// Residual terminal capacity: > 0 to the source, < 0 to the sink.
    tr: Vec<i64>,
    parent: Vec<Parent>,
    in_sink_tree: Vec<bool>,
    stamp: Vec<u64>,
    dist: Vec<u32>,
}

const NONE: u32 = u32::MAX;

impl Graph {
    fn new(from_source: &[i64], to_sink: &[i64], arcs: &[(u32, u32, i64)]) -> Graph {
        let n = from_source.len();
        let mut g = Graph {
            first: vec![NONE; n],
            next: Vec::with_capacity(2 * arcs.len()),
            head: Vec::with_capacity(2 * arcs.len()),
            rcap: Vec::with_capacity(2 * arcs.len()),
            tr: vec![0; n],
            parent: vec![Parent::Free; n],
            in_sink_tree: vec![false; n],
            stamp: vec![0; n],
            dist: vec![0; n],
        };
        for i in 0..n {
            // What both terminals carry goes straight through; only the difference is residual.
            g.tr[i] = from_source[i] - to_sink[i];
        }
        for &(tail, head, cap) in arcs {
            for (from, to, c) in [(tail, head, cap), (head, tail, 0)] {
                let a = g.head.len() as u32;
                g.head.push(to);
                g.rcap.push(c);
                g.next.push(g.first[from as usize]);
                g.first[from as usize] = a;
            }
        }
        g
    }

    fn arcs_of(&self, i: usize) -> impl Iterator<Item = u32> + '_ {
        let mut a = self.first[i];
        std::iter::from_fn(move || {
            (a != NONE).then(|| {
                let cur = a;
                a = self.next[cur as usize];
                cur
            })
        })
    }

    /// The arc's capacity in the direction a tree grows along it: out of a source-tree node,
    /// into a sink-tree node.
    fn grow_cap(&self, a: u32, sink: bool) -> i64 {
        if sink {
            self.rcap[(a ^ 1) as usize]
        } else {
            self.rcap[a as usize]
        }
    }

    fn max_flow(&mut self) {
        let n = self.tr.len();
        let mut active = std::collections::VecDeque::new();
        let mut queued = vec![false; n];
        for i in 0..n {
            if self.tr[i] != 0 {
                self.parent[i] = Parent::Terminal;
                self.in_sink_tree[i] = self.tr[i] < 0;
                self.dist[i] = 1;
                active.push_back(i as u32);
                queued[i] = true;
            }
        }
        let mut time = 0u64;
        let mut orphans = Vec::new();
        let mut current: Option<u32> = None;
        loop {
            let i = match current.take() {
                Some(i) => i,
                None => match active.pop_front() {
                    Some(i) => {
                        queued[i as usize] = false;
                        i
                    }
                    None => break,
                },
            };
            let iu = i as usize;
            if self.parent[iu] == Parent::Free {
                continue;
            }
            let sink = self.in_sink_tree[iu];
            // Growth: free neighbours join i's tree; a neighbour in the other tree is a path.
            let mut meet = None;
            let mut a = self.first[iu];
            while a != NONE {
                if self.grow_cap(a, sink) > 0 {
                    let j = self.head[a as usize] as usize;
                    if self.parent[j] == Parent::Free {
                        self.parent[j] = Parent::Arc(a ^ 1);
                        self.in_sink_tree[j] = sink;
                        self.stamp[j] = self.stamp[iu];
                        self.dist[j] = self.dist[iu] + 1;
                        if !queued[j] {
                            active.push_back(j as u32);
                            queued[j] = true;
                        }
                    } else if self.in_sink_tree[j] != sink {
                        meet = Some(a);
                        break;
                    } else if self.stamp[j] <= self.stamp[iu] && self.dist[j] > self.dist[iu] {
                        // a shorter way to the terminal
                        self.parent[j] = Parent::Arc(a ^ 1);
                        self.stamp[j] = self.stamp[iu];
                        self.dist[j] = self.dist[iu] + 1;
                    }
                }
                a = self.next[a as usize];
            }
            let Some(a) = meet else { continue };
            time += 1;
            // The middle arc, from the source tree to the sink tree.
            let mid = if sink { a ^ 1 } else { a };
            self.augment(mid, &mut orphans);
            self.adopt(&mut orphans, time, &mut active, &mut queued);
            if self.parent[iu] != Parent::Free {
                current = Some(i); // i may meet the other tree again
            }
        }
    }

    fn augment(&mut self, mid: u32, orphans: &mut Vec<u32>) {
        let s_end = self.head[(mid ^ 1) as usize] as usize;
        let t_end = self.head[mid as usize] as usize;
        // The bottleneck.
        let mut b = self.rcap[mid as usize];
        let mut i = s_end;
        while let Parent::Arc(a) = self.parent[i] {
            b = b.min(self.rcap[(a ^ 1) as usize]);
            i = self.head[a as usize] as usize;
        }
        b = b.min(self.tr[i]);
        let mut i = t_end;
        while let Parent::Arc(a) = self.parent[i] {
            b = b.min(self.rcap[a as usize]);
            i = self.head[a as usize] as usize;
        }
        b = b.min(-self.tr[i]);
        // Push b along the path; saturated tree arcs make orphans.
        self.rcap[mid as usize] -= b;
        self.rcap[(mid ^ 1) as usize] += b;
        let mut i = s_end;
        while let Parent::Arc(a) = self.parent[i] {
            self.rcap[a as usize] += b;
            self.rcap[(a ^ 1) as usize] -= b;
            if self.rcap[(a ^ 1) as usize] == 0 {
                self.parent[i] = Parent::Orphan;
                orphans.push(i as u32);
            }
            i = self.head[a as usize] as usize;
        }
        self.tr[i] -= b;
        if self.tr[i] == 0 {
            self.parent[i] = Parent::Orphan;
            orphans.push(i as u32);
        }
        let mut i = t_end;
        while let Parent::Arc(a) = self.parent[i] {
            self.rcap[(a ^ 1) as usize] += b;
            self.rcap[a as usize] -= b;
            if self.rcap[a as usize] == 0 {
                self.parent[i] = Parent::Orphan;
                orphans.push(i as u32);
            }
            i = self.head[a as usize] as usize;
        }
        self.tr[i] += b;
        if self.tr[i] == 0 {
            self.parent[i] = Parent::Orphan;
            orphans.push(i as u32);
        }
    }

    /// Distance from j to its terminal through valid parents (stamping the path with `time`),
    /// or None when the path ends at an orphan.
    fn origin_distance(&mut self, j: usize, time: u64) -> Option<u32> {
        let mut d = 0u32;
        let mut k = j;
        loop {
            if self.stamp[k] == time {
                d += self.dist[k];
                break;
            }
            match self.parent[k] {
                Parent::Terminal => {
                    self.stamp[k] = time;
                    self.dist[k] = 1;
                    d += 1;
                    break;
                }
                Parent::Arc(a) => {
                    d += 1;
                    k = self.head[a as usize] as usize;
                }
                Parent::Orphan | Parent::Free => return None,
            }
        }
        // Stamp the path so later searches stop early.
        let mut k = j;
        let mut dk = d;
        while self.stamp[k] != time {
            self.stamp[k] = time;
            self.dist[k] = dk;
            dk -= 1;
            let Parent::Arc(a) = self.parent[k] else { break };
            k = self.head[a as usize] as usize;
        }
        Some(d)
    }

    fn adopt(&mut self, orphans: &mut Vec<u32>, time: u64, active: &mut std::collections::VecDeque<u32>, queued: &mut [bool]) {
        while let Some(i) = orphans.pop() {
            let iu = i as usize;
            let sink = self.in_sink_tree[iu];
            // A new parent in the same tree, joined by a residual arc, whose own path is valid.
            let mut best: Option<(u32, u32)> = None;
            let mut next = self.first[iu];
            while next != NONE {
                let a = next;
                next = self.next[a as usize];
                // the arc from the candidate parent j to i (source tree), from i to j (sink tree)
                if self.grow_cap(a ^ 1, sink) <= 0 {
                    continue;
                }
                let j = self.head[a as usize] as usize;
                if self.in_sink_tree[j] != sink || matches!(self.parent[j], Parent::Free) {
                    continue;
                }
                if let Some(d) = self.origin_distance(j, time) {
                    if best.map_or(true, |(_, bd)| d < bd) {
                        best = Some((a, d));
                    }
                }
            }
            if let Some((a, d)) = best {
                self.parent[iu] = Parent::Arc(a);
                self.stamp[iu] = time;
                self.dist[iu] = d + 1;
                continue;
            }
            // None: i leaves its tree; its neighbours in the tree become active, its children orphans.
            let mut next = self.first[iu];
            while next != NONE {
                let a = next;
                next = self.next[a as usize];
                let j = self.head[a as usize] as usize;
                if self.in_sink_tree[j] != sink || matches!(self.parent[j], Parent::Free) {
                    continue;
                }
                if self.grow_cap(a ^ 1, sink) > 0 && !queued[j] {
                    active.push_back(j as u32);
                    queued[j] = true;
                }
                if self.parent[j] == Parent::Arc(a ^ 1) {
                    self.parent[j] = Parent::Orphan;
                    orphans.push(j as u32);
                }
            }
            self.parent[iu] = Parent::Free;
        }
    }

    /// Nodes the residual graph reaches from the source.
    fn source_side(&self) -> Vec<bool> {
        let n = self.tr.len();
        let mut seen = vec![false; n];
        let mut stack: Vec<usize> = (0..n).filter(|&i| self.tr[i] > 0).collect();
        for &i in &stack {
            seen[i] = true;
        }
        while let Some(i) = stack.pop() {
            for a in self.arcs_of(i) {
                let j = self.head[a as usize] as usize;
                if self.rcap[a as usize] > 0 && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        seen
    }
}

/// The source side of the minimum s-t cut reached from s in the residual graph of a maximum
/// flow. Node i has capacity `from_source[i]` from s and `to_sink[i]` to t (both >= 0);
/// `arcs` are (tail, head, capacity >= 0) between nodes. Returns whether each node is on the
/// source side.
pub fn source_side(from_source: &[i64], to_sink: &[i64], arcs: &[(u32, u32, i64)]) -> Vec<bool> {
    assert_eq!(from_source.len(), to_sink.len(), "one terminal capacity of each kind per node");
    let n = from_source.len();
    // A node whose terminal preference exceeds all its arcs is on the same side in every
    // minimum cut: to the source when from_source - to_sink > its outgoing capacity (on the
    // sink side it would make any cut larger than moving it), to the sink when to_sink -
    // from_source > its incoming capacity. Fixing it makes an arc between it and a neighbour
    // one to the neighbour's terminal (or never cut), which may fix that neighbour in turn:
    // the fixed nodes spread from where the data term is decisive. Only the others go into the
    // flow: in a labelling move, the triangles near where the labels may change.
    #[derive(Clone, Copy, PartialEq)]
    enum Side {
        Free(u32),
        Source,
        Sink,
    }
    // margin[i] = (to the source, to the sink); > 0 fixes the node
    let mut margin: Vec<(i64, i64)> = (0..n).map(|i| (from_source[i] - to_sink[i], to_sink[i] - from_source[i])).collect();
    let mut start = vec![0u32; n + 1];
    for &(a, b, c) in arcs {
        margin[a as usize].0 -= c;
        margin[b as usize].1 -= c;
        start[a as usize + 1] += 1;
        start[b as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut nbr = vec![(0u32, 0i64); start[n] as usize];
    for &(a, b, c) in arcs {
        nbr[fill[a as usize] as usize] = (b, c);
        fill[a as usize] += 1;
        nbr[fill[b as usize] as usize] = (a, c);
        fill[b as usize] += 1;
    }
    let mut side = vec![Side::Free(0); n];
    let mut stack: Vec<u32> = Vec::new();
    let fix = |i: usize, side: &mut Vec<Side>, stack: &mut Vec<u32>, margin: &[(i64, i64)]| {
        if side[i] == Side::Free(0) {
            if margin[i].0 > 0 {
                side[i] = Side::Source;
                stack.push(i as u32);
            } else if margin[i].1 > 0 {
                side[i] = Side::Sink;
                stack.push(i as u32);
            }
        }
    };
    for i in 0..n {
        fix(i, &mut side, &mut stack, &margin);
    }
    while let Some(k) = stack.pop() {
        let to_source = side[k as usize] == Side::Source;
        for e in start[k as usize]..start[k as usize + 1] {
            let (j, c) = nbr[e as usize];
            let j = j as usize;
            if side[j] == Side::Free(0) {
                if to_source {
                    margin[j].0 += c;
                } else {
                    margin[j].1 += c;
                }
                fix(j, &mut side, &mut stack, &margin);
            }
        }
    }
    let mut m = 0u32;
    for s in side.iter_mut() {
        if let Side::Free(_) = s {
            *s = Side::Free(m);
            m += 1;
        }
    }
    let mut fs = Vec::with_capacity(m as usize);
    let mut ts = Vec::with_capacity(m as usize);
    for i in 0..n {
        if let Side::Free(_) = side[i] {
            fs.push(from_source[i]);
            ts.push(to_sink[i]);
        }
    }
    let mut kept = Vec::new();
    for &(a, b, c) in arcs {
        match (side[a as usize], side[b as usize]) {
            (Side::Free(x), Side::Free(y)) => kept.push((x, y, c)),
            // cut exactly when b is on the sink side: an arc from the source
            (Side::Source, Side::Free(y)) => fs[y as usize] += c,
            // cut exactly when a is on the source side: an arc to the sink
            (Side::Free(x), Side::Sink) => ts[x as usize] += c,
            // never cut, or always cut (a constant)
            _ => {}
        }
    }
    let mut g = Graph::new(&fs, &ts, &kept);
    g.max_flow();
    let reduced = g.source_side();
    side.iter()
        .map(|s| match *s {
            Side::Free(x) => reduced[x as usize],
            Side::Source => true,
            Side::Sink => false,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::source_side;

    /// The smallest source side by brute force over every cut (small graphs).
    fn brute(from_source: &[i64], to_sink: &[i64], arcs: &[(u32, u32, i64)]) -> Vec<bool> {
        let n = from_source.len();
        let mut best: Option<(i64, u32, u32)> = None; // (value, size, mask)
        for mask in 0u32..(1 << n) {
            let inside = |i: usize| mask >> i & 1 == 1;
            let mut v = 0;
            for i in 0..n {
                v += if inside(i) { to_sink[i] } else { from_source[i] };
            }
            for &(a, b, c) in arcs {
                if inside(a as usize) && !inside(b as usize) {
                    v += c;
                }
            }
            let key = (v, mask.count_ones(), mask);
            if best.map_or(true, |b| (key.0, key.1) < (b.0, b.1)) {
                best = Some(key);
            }
        }
        let mask = best.unwrap().2;
        (0..n).map(|i| mask >> i & 1 == 1).collect()
    }

    #[test]
    fn the_source_side_is_the_smallest_minimum_cut_on_random_graphs() {
        // A small linear congruential generator: the test needs no crate.
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = |m: u64| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 33) % m
        };
        for _ in 0..400 {
            let n = 1 + rnd(10) as usize;
            let from_source: Vec<i64> = (0..n).map(|_| if rnd(3) == 0 { 0 } else { rnd(9) as i64 }).collect();
            let to_sink: Vec<i64> = (0..n).map(|_| if rnd(3) == 0 { 0 } else { rnd(9) as i64 }).collect();
            let m = rnd(3 * n as u64 + 1) as usize;
            let arcs: Vec<(u32, u32, i64)> =
                (0..m).map(|_| (rnd(n as u64) as u32, rnd(n as u64) as u32, rnd(7) as i64)).filter(|a| a.0 != a.1).collect();
            // The smallest minimum source side is unique (minimum cuts are closed under intersection).
            assert_eq!(source_side(&from_source, &to_sink, &arcs), brute(&from_source, &to_sink, &arcs), "{from_source:?} {to_sink:?} {arcs:?}");
        }
    }

    #[test]
    fn a_chain_is_cut_at_its_weakest_arc() {
        // s -> 0 -> 1 -> 2 -> 3 -> t, the arc 1 -> 2 the weakest
        let side = source_side(&[10, 0, 0, 0], &[0, 0, 0, 10], &[(0, 1, 5), (1, 2, 2), (2, 3, 7)]);
        assert_eq!(side, vec![true, true, false, false]);
    }
}
