//! Dropping the past: once the root has moved down, no search, update or revision visits the
//! nodes above it or the entries before a sequence reaches it again, yet they stay in the
//! arenas. `Tree::compact` rewrites the arenas in place with the root's subtree alone — its
//! belief nodes (the root first), their action nodes and observation edges, and the live entries
//! of the sequences through the root, each now starting at its root entry — so that the arenas
//! stop growing with the mission: the next searches fill the room the past leaves. Statistics are
//! copied, not recomputed: they are already those of exactly these entries. The entries, the
//! large arena, are found and moved in passes in memory order (following a node's particle list
//! instead would cost a cache miss per entry); the subtree's nodes and edges are found by
//! following the tree's links.

use super::histories::{DEAD, Entry, NONE, START};
use super::tree::{BeliefNode, Tree};

impl<S: Clone, O: Clone + Eq> Tree<S, O> {
    /// Compacts the arenas when the root's subtree holds at most `fraction` of the stored
    /// entries (so that the copying costs, amortised, a bounded share of the search that
    /// filled them); returns whether it did.
    pub fn compact_if_sparse(&mut self, fraction: f64) -> bool {
        let stored = self.histories.len();
        let sequences = self.sequences_through_root(0);
        let kept: usize = sequences.iter().map(|&(r, end)| (end - r + 1) as usize).sum();
        if stored == 0 || kept as f64 > fraction * stored as f64 {
            return false;
        }
        self.compact(&sequences);
        true
    }

    /// Keeps the root's subtree alone (see the module documentation), given the sequences
    /// through the root (`Tree::sequences_through_root`); in place: what is kept
    /// moves towards the front of each arena in its old order (so nothing is overwritten before
    /// it moves) and the arenas are truncated. Their capacity stays for the searches to come:
    /// handing hundreds of megabytes back to the system and faulting them in again would cost
    /// more than the copy.
    fn compact(&mut self, sequences: &[(u32, u32)]) {
        let kept = self.subtree_nodes();
        let mut node_map = vec![NONE; self.nodes.len()];
        for (new, &old) in kept.iter().enumerate() {
            node_map[old as usize] = new as u32;
        }
        let old_first: Vec<u32> = kept.iter().map(|&n| self.nodes[n as usize].first_child).collect();
        let new_first = self.compact_actions(&kept, &node_map);
        self.compact_edges(&node_map);
        for (new, &old) in kept.iter().enumerate() {
            let node = self.nodes[old as usize];
            self.nodes[new] = BeliefNode { first_child: new_first[new], particles: NONE, ..node };
        }
        self.nodes.truncate(kept.len());
        self.paths.renumber(sequences);
        self.compact_entries(sequences, |entry| {
            let node = node_map[entry.node as usize];
            // Action children moved as a block with their belief node.
            let qnode = if entry.qnode == NONE { NONE } else { new_first[node as usize] + (entry.qnode - old_first[node as usize]) };
            (node, qnode)
        });
        // Descendants are created after their ancestors: the root is the subtree's first node.
        debug_assert_eq!(kept[0], self.root);
        self.root = 0;
        self.link_particles();
        self.index = None;
    }

    /// The belief nodes of the root's subtree in increasing index order (the root, created
    /// before its descendants, first).
    fn subtree_nodes(&self) -> Vec<u32> {
        let mut queue = vec![self.root];
        let mut next = 0;
        while next < queue.len() {
            let v = self.nodes[queue[next] as usize];
            next += 1;
            for q in (v.first_child != NONE).then_some(v.first_child..v.first_child + v.num_children).into_iter().flatten() {
                let mut e = self.actions[q as usize].first_edge;
                while e != NONE {
                    queue.push(self.edges[e as usize].child);
                    e = self.edges[e as usize].next;
                }
            }
        }
        queue.sort_unstable();
        queue
    }

    /// Moves the action blocks of the `kept` nodes to the front, in their old order; returns
    /// each kept node's new first child (by new node index).
    fn compact_actions(&mut self, kept: &[u32], node_map: &[u32]) -> Vec<u32> {
        let mut blocks: Vec<u32> = kept.iter().copied().filter(|&n| self.nodes[n as usize].first_child != NONE).collect();
        blocks.sort_unstable_by_key(|&n| self.nodes[n as usize].first_child);
        let mut new_first = vec![NONE; kept.len()];
        let mut cursor = 0u32;
        for n in blocks {
            let v = self.nodes[n as usize];
            new_first[node_map[n as usize] as usize] = cursor;
            self.actions.copy_within(v.first_child as usize..(v.first_child + v.num_children) as usize, cursor as usize);
            cursor += v.num_children;
        }
        self.actions.truncate(cursor as usize);
        new_first
    }

    /// Moves the edges of the (already moved) action nodes to the front, in their old order,
    /// pointing at the new node indices.
    fn compact_edges(&mut self, node_map: &[u32]) {
        let mut kept: Vec<u32> = Vec::new();
        for q in &self.actions {
            let mut e = q.first_edge;
            while e != NONE {
                kept.push(e);
                e = self.edges[e as usize].next;
            }
        }
        kept.sort_unstable();
        let mut edge_map = vec![NONE; self.edges.len()];
        for (new, &old) in kept.iter().enumerate() {
            edge_map[old as usize] = new as u32;
        }
        let moved = |e: u32| if e == NONE { NONE } else { edge_map[e as usize] };
        for (new, &old) in kept.iter().enumerate() {
            self.edges.swap(new, old as usize);
            let edge = &mut self.edges[new];
            edge.child = node_map[edge.child as usize];
            edge.next = moved(edge.next);
        }
        self.edges.truncate(kept.len());
        for q in &mut self.actions {
            q.first_edge = moved(q.first_edge);
        }
    }

    /// Moves the live entries of `sequences` (root entry, last entry; in arena order) to the
    /// front, in order, each sequence now starting at its root entry; `remap` gives an entry's
    /// new (node, action node).
    fn compact_entries(&mut self, sequences: &[(u32, u32)], remap: impl Fn(&Entry) -> (u32, u32)) {
        let mut c = 0usize;
        for &(r, end) in sequences {
            for i in r..=end {
                let old = self.histories.entries[i as usize];
                debug_assert!(!old.has(DEAD), "a live sequence has no dead entry");
                let (node, qnode) = remap(&old);
                let flags = if i == r { old.flags | START } else { old.flags };
                self.histories.entries[c] = Entry { node, qnode, next_particle: NONE, flags, ..old };
                self.histories.states.swap(c, i as usize);
                c += 1;
            }
        }
        self.histories.entries.truncate(c);
        self.histories.states.truncate(c);
    }

    /// Rebuilds every node's particle list from the entries (newest first, as `push_entry` keeps it).
    fn link_particles(&mut self) {
        for (id, entry) in self.histories.entries.iter_mut().enumerate() {
            let head = &mut self.nodes[entry.node as usize].particles;
            entry.next_particle = *head;
            *head = id as u32;
        }
    }
}
