//! Which points are detached: fragments that no constraint reaches, found by union-find
//! over the intact bonds, and the bounded search that skips that update after breaks
//! when every broken bond's ends are still connected nearby.

use crate::discretization::body::Body;
use crate::error::Result;
use crate::memory;

use super::layout::TangentLayout;
use super::state::MechanicalState;

/// Points searched at most when checking that a broken bond's ends stay connected.
const CONNECTIVITY_SEARCH_POINTS: usize = 64;

/// The bonds of each point, as CSR (pointers, bond ids).
fn point_bonds(body: &Body) -> Result<(Vec<u32>, Vec<u32>)> {
    let n = body.n_points();
    let what = "the point-to-bond lists";
    let mut count = memory::filled(what, n + 1, 0u32)?;
    for b in 0..body.bonds.len() {
        count[body.bonds.i[b] as usize + 1] += 1;
        count[body.bonds.j[b] as usize + 1] += 1;
    }
    for p in 0..n {
        count[p + 1] += count[p];
    }
    let mut next = memory::collect(what, count.iter().copied())?;
    let mut adj = memory::filled(what, count[n] as usize, 0u32)?;
    for b in 0..body.bonds.len() {
        for p in [body.bonds.i[b], body.bonds.j[b]] {
            adj[next[p as usize] as usize] = b as u32;
            next[p as usize] += 1;
        }
    }
    Ok((count, adj))
}

/// The connectivity of the intact bonds: scratch of the union-find and of the bounded
/// search, the point-to-bond lists, and the bonds broken since the last update.
#[derive(Clone)]
pub(crate) struct ConnectivityTracker {
    /// Scratch of `update` (union-find parents, anchored roots).
    uf_parent: Vec<u32>,
    uf_anchored: Vec<bool>,
    /// Bonds broken since the last update (`update_after_breaks`).
    broken_since_check: Vec<u32>,
    /// Bonds of each point (CSR over bond ids) and the bounded search's scratch.
    adj_ptr: Vec<u32>,
    adj: Vec<u32>,
    seen: Vec<u32>,
    seen_stamp: u32,
    queue: Vec<u32>,
}

impl ConnectivityTracker {
    pub(super) fn new(body: &Body) -> Result<ConnectivityTracker> {
        let (adj_ptr, adj) = point_bonds(body)?;
        Ok(ConnectivityTracker {
            uf_parent: Vec::new(),
            uf_anchored: Vec::new(),
            broken_since_check: Vec::new(),
            adj_ptr,
            adj,
            seen: memory::filled("the connectivity marks", body.n_points(), 0)?,
            seen_stamp: 0,
            queue: Vec::with_capacity(CONNECTIVITY_SEARCH_POINTS),
        })
    }

    /// Records a broken bond for the next `update_after_breaks`.
    pub(super) fn note_break(&mut self, b: u32) {
        self.broken_since_check.push(b);
    }

    /// Sets `state.detached`: a mechanical point is detached when its component of the
    /// intact bonds holds no constrained point, or when it is held. A point newly
    /// detached gets its hold position (its displacement now) and is queued in
    /// `newly_detached`.
    pub(super) fn update(
        &mut self,
        body: &Body,
        layout: &TangentLayout,
        state: &mut MechanicalState,
        newly_detached: &mut Vec<u32>,
    ) {
        self.broken_since_check.clear();
        let n = body.n_points();
        // scratch kept between calls: no allocation per breakage round
        let mut parent = std::mem::take(&mut self.uf_parent);
        let mut anchored = std::mem::take(&mut self.uf_anchored);
        parent.clear();
        parent.extend(0..n as u32);
        anchored.clear();
        anchored.resize(n, false);
        fn find(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                parent[x as usize] = parent[parent[x as usize] as usize];
                x = parent[x as usize];
            }
            x
        }
        for b in 0..body.bonds.len() {
            if state.intact[b] {
                let a = find(&mut parent, body.bonds.i[b]);
                let c = find(&mut parent, body.bonds.j[b]);
                if a != c {
                    parent[a.max(c) as usize] = a.min(c);
                }
            }
        }
        for p in 0..n {
            if layout.mech[p] && layout.constrained[p] {
                let r = find(&mut parent, p as u32) as usize;
                anchored[r] = true;
            }
        }
        for p in 0..n {
            if !layout.mech[p] {
                continue;
            }
            let r = find(&mut parent, p as u32) as usize;
            let det = !anchored[r] || state.held[p];
            if det && !state.detached[p] {
                state.hold[p] = state.u[p];
                newly_detached.push(p as u32);
            }
            state.detached[p] = det;
        }
        self.uf_parent = parent;
        self.uf_anchored = anchored;
    }

    /// `update` after bonds broke, skipped when it provably changes nothing: if the two
    /// ends of every bond broken since the last update are still connected by intact
    /// bonds, every path through a broken bond can be rerouted, so the connected
    /// components, hence the anchored and detached points, are unchanged. Each such
    /// check is a breadth-first search from one end, bounded to
    /// `CONNECTIVITY_SEARCH_POINTS` points (a neighbour is usually found among the
    /// common neighbours); an unfinished search falls back to the full update.
    pub(super) fn update_after_breaks(
        &mut self,
        body: &Body,
        layout: &TangentLayout,
        state: &mut MechanicalState,
        newly_detached: &mut Vec<u32>,
    ) {
        let mut all_connected = true;
        for k in 0..self.broken_since_check.len() {
            let b = self.broken_since_check[k] as usize;
            if !self.connected_nearby(body, &state.intact, body.bonds.i[b], body.bonds.j[b]) {
                all_connected = false;
                break;
            }
        }
        if all_connected {
            self.broken_since_check.clear();
        } else {
            self.update(body, layout, state, newly_detached);
        }
    }

    /// Whether `a` reaches `b` through intact bonds within the bounded search.
    fn connected_nearby(&mut self, body: &Body, intact: &[bool], a: u32, b: u32) -> bool {
        self.seen_stamp = self.seen_stamp.wrapping_add(1);
        if self.seen_stamp == 0 {
            self.seen.iter_mut().for_each(|v| *v = 0);
            self.seen_stamp = 1;
        }
        let stamp = self.seen_stamp;
        self.queue.clear();
        self.queue.push(a);
        self.seen[a as usize] = stamp;
        let mut head = 0;
        while head < self.queue.len() {
            let p = self.queue[head] as usize;
            head += 1;
            for &bond in &self.adj[self.adj_ptr[p] as usize..self.adj_ptr[p + 1] as usize] {
                let bond = bond as usize;
                if !intact[bond] {
                    continue;
                }
                let (i, j) = (body.bonds.i[bond], body.bonds.j[bond]);
                let q = if i as usize == p { j } else { i };
                if q == b {
                    return true;
                }
                if self.seen[q as usize] != stamp {
                    if self.queue.len() >= CONNECTIVITY_SEARCH_POINTS {
                        return false;
                    }
                    self.seen[q as usize] = stamp;
                    self.queue.push(q);
                }
            }
        }
        false
    }
}
