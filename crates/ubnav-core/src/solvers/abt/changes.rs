//! How ABT follows a model change (Kurniawati & Yadav 2013, Section 5). For a model that
//! implements [`ChangeableModel`], ABT
//!
//! 1. finds the candidate entries through a spatial index over the states of its histories
//!    (a hashed uniform grid over the keys, see [`StateIndex`]), keeping only live entries
//!    in the current root's subtree (the past is not revised);
//! 2. works out, per affected sequence, the first entry whose step must be simulated again: the
//!    entry itself when its outgoing transition or reward changed, the entry before it when the
//!    observation received on reaching it changed or the state is no longer valid; a sequence
//!    whose root entry is invalid is deleted. The candidates are examined in entry order, and a
//!    sequence's candidates after that first entry are skipped: the model's exact test
//!    ([`ChangeableModel::refine`]) runs only where it can still move the point; a sequence
//!    whose leaf was valued by a rollout that met a region (the box its states span, module
//!    `paths`) is simulated again from its leaf at the latest;
//! 3. undoes the back-up of every affected sequence, writes it anew from the root with the
//!    unaffected prefix, simulates it again from the first affected entry with the changed model
//!    (that entry's action, then the search's own choices down to a new leaf), and backs the new
//!    returns up — so the Q-values are corrected instead of the tree being discarded.
//!
//! A change that alters the distribution of the hidden state rather than its dynamics (a new
//! target prior) says so with [`ChangeImpact::remap`]: every root particle is passed through
//! [`ChangeableModel::remap_state`] and every sequence through the root is simulated again from
//! its root entry with the remapped state.

use std::collections::HashMap;

use rstar::{AABB, Envelope};

use crate::changes::{ChangeFlags, ChangeImpact, ChangeableModel, flags_of};
use crate::error::ModelError;

use super::histories::{DEAD, NONE, START, TERMINAL};
use super::tree::{Params, Tree};
use crate::solvers::search::Counters;

/// One cell of the index: the entries whose key fell in it and the bounding box of those keys.
#[derive(Debug)]
struct Bucket<K> {
    min: K,
    max: K,
    entries: Vec<u32>,
}

/// A spatial index over the keys of the states of the live entries in the root's subtree: a
/// uniform grid with the cell edges of [`ChangeableModel::index_cell`], each cell a bucket of
/// entries with the bounding box of their keys (cells are hashed; two cells sharing a hash share
/// a bucket, whose box then covers both, so a query never misses an entry).
///
/// Built lazily, when a change arrives, and brought up to date at every later change by adding
/// the entries created since; adding one costs a hash look-up, so that keeping the index stays a
/// small part of a revision. Entries that died or left the root's subtree since are filtered out
/// at query time.
#[derive(Debug)]
pub struct StateIndex<K: rstar::Point<Scalar = f64> + Copy> {
    cell: Option<K>,
    buckets: Vec<Bucket<K>>,
    lookup: HashMap<u64, usize>,
    /// Entries below this index have been considered.
    indexed: u32,
    points: usize,
}

impl<K: rstar::Point<Scalar = f64> + Copy> StateIndex<K> {
    pub(super) fn new(cell: Option<K>) -> Self {
        Self { cell, buckets: Vec::new(), lookup: HashMap::new(), indexed: 0, points: 0 }
    }

    /// Points indexed (dead ones included).
    pub fn len(&self) -> usize {
        self.points
    }

    pub fn is_empty(&self) -> bool {
        self.points == 0
    }

    /// The hash of the cell holding `key` (0 for every key without cells).
    fn cell_of(&self, key: &K) -> u64 {
        let Some(cell) = &self.cell else { return 0 };
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for d in 0..K::DIMENSIONS {
            let edge = cell.nth(d);
            let i = if edge.is_finite() && edge > 0.0 { (key.nth(d) / edge).floor() as i64 } else { 0 };
            h = (h ^ i as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
        h
    }

    /// Adds entry `e` with key `key`; `last` caches the bucket of the previous insertion (the
    /// steps of a sequence mostly stay in one cell).
    pub(super) fn insert(&mut self, e: u32, key: K, last: &mut Option<(u64, usize)>) {
        let id = self.cell_of(&key);
        let b = match *last {
            Some((cached, b)) if cached == id => b,
            _ => {
                let next = self.buckets.len();
                let b = *self.lookup.entry(id).or_insert(next);
                if b == next {
                    self.buckets.push(Bucket { min: key, max: key, entries: Vec::new() });
                }
                *last = Some((id, b));
                b
            }
        };
        let bucket = &mut self.buckets[b];
        bucket.min = K::generate(|d| bucket.min.nth(d).min(key.nth(d)));
        bucket.max = K::generate(|d| bucket.max.nth(d).max(key.nth(d)));
        bucket.entries.push(e);
        self.points += 1;
    }

    /// The entries of every bucket whose box meets the box `[min, max]` (a superset of the
    /// entries whose key lies in it).
    pub(super) fn candidates<'a>(&'a self, min: &'a K, max: &'a K) -> impl Iterator<Item = u32> + 'a {
        let meets = |b: &Bucket<K>| (0..K::DIMENSIONS).all(|d| b.min.nth(d) <= max.nth(d) && b.max.nth(d) >= min.nth(d));
        self.buckets.iter().filter(move |b| meets(b)).flat_map(|b| b.entries.iter().copied())
    }
}

/// What a revision did in one tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(super) struct Revision {
    /// Live entries in the root's subtree whose key lies in a region.
    pub flagged_entries: usize,
    /// Flagged entries that make their sequence change (changed by the exact test and not
    /// vouched unchanged by the model), up to the first in each sequence.
    pub affected_entries: usize,
    /// Rollout-valued leaves of the root's subtree whose rollout met a region.
    pub reached_rollouts: usize,
    pub revised_sequences: usize,
    pub deleted_sequences: usize,
    /// Entries of the root's subtree undone (the revised and deleted sequences' parts from the root).
    pub undone_entries: usize,
    pub indexed_entries: usize,
    pub model_steps: u64,
}

impl<S: Clone, O: Clone + Eq> Tree<S, O> {
    /// Brings the spatial index up to date with the entries added since it was last used.
    fn sync_index<M: ChangeableModel<State = S, Observation = O>>(&mut self, model: &M) {
        let mut index = match self.index.take().and_then(|b| b.downcast::<StateIndex<M::SpatialKey>>().ok()) {
            Some(index) => *index,
            None => StateIndex::new(model.index_cell()),
        };
        let mut last = None;
        for (r, end) in self.sequences_through_root(index.indexed) {
            for i in r..=end {
                if !self.histories.entries[i as usize].has(DEAD) {
                    index.insert(i, model.spatial_key(&self.histories.states[i as usize]), &mut last);
                }
            }
        }
        index.indexed = self.histories.len() as u32;
        self.index = Some(Box::new(index));
    }

    /// The live entries of the root's subtree whose key lies in a region of `impact`, in
    /// increasing entry order, and the number of points in the index. The model's exact test
    /// ([`ChangeableModel::refine`]) is left to the caller, which needs it only up to the first
    /// affected entry of each sequence.
    pub(super) fn candidate_entries<M: ChangeableModel<State = S, Observation = O>>(&mut self, model: &M, impact: &ChangeImpact<M::SpatialKey>) -> (Vec<u32>, usize) {
        self.sync_index(model);
        let index = self.index.as_ref().and_then(|b| b.downcast_ref::<StateIndex<M::SpatialKey>>()).expect("just synced");
        // Marked per entry over the regions, then read in entry order: no sort of the candidates.
        const UNKNOWN: u8 = 0;
        const INSIDE: u8 = 1;
        const GONE: u8 = 2;
        let mut mark = vec![UNKNOWN; self.histories.len()];
        for region in &impact.regions {
            let envelope = AABB::from_corners(region.min, region.max);
            for e in index.candidates(&region.min, &region.max) {
                let i = e as usize;
                if mark[i] == UNKNOWN && envelope.contains_point(&model.spatial_key(&self.histories.states[i])) {
                    // Whether the entry is live in the root's subtree, looked up once.
                    mark[i] = if self.root_entry(e).is_some() { INSIDE } else { GONE };
                }
            }
        }
        let inside = mark.into_iter().enumerate().filter(|&(_, m)| m == INSIDE).map(|(e, _)| e as u32).collect();
        (inside, index.len())
    }

    /// Whether the model vouches that entry `e`'s step (to the next entry) is unchanged.
    fn step_unchanged<M: ChangeableModel<State = S, Observation = O>>(&self, model: &M, e: u32, flags: ChangeFlags) -> bool {
        let entries = &self.histories.entries;
        let entry = entries[e as usize];
        let Some(next) = entries.get(e as usize + 1) else { return false };
        if entry.qnode == NONE || entry.has(TERMINAL) || next.has(START) {
            return false;
        }
        let q = &self.actions[entry.qnode as usize];
        let mut edge = q.first_edge;
        while edge != NONE && self.edges[edge as usize].child != next.node {
            edge = self.edges[edge as usize].next;
        }
        if edge == NONE {
            return false;
        }
        let (state, next_state) = (&self.histories.states[e as usize], &self.histories.states[e as usize + 1]);
        model.step_unchanged(state, q.action as crate::pomdp::ActionId, next_state, &self.edges[edge as usize].observation, entry.reward, flags) == Some(true)
    }

    /// Examines entry `e` of the sequence with root entry `r`, whose revision point so far is
    /// `first` (the first entry to simulate again, `u32::MAX` for none) and `delete`, moving the
    /// point earlier as the change requires; whether `e` affects its sequence.
    fn examine<M: ChangeableModel<State = S, Observation = O>>(&self, model: &M, impact: &ChangeImpact<M::SpatialKey>, r: u32, e: u32, first: &mut u32, delete: &mut bool) -> bool {
        let flags = flags_of(model, impact, &self.histories.states[e as usize]);
        let mut affects = false;
        if flags.contains(ChangeFlags::DELETED) {
            affects = true;
            if e == r {
                (*first, *delete) = (r, true);
            } else {
                *first = (*first).min(e - 1);
            }
        }
        if (flags.contains(ChangeFlags::TRANSITION) || flags.contains(ChangeFlags::REWARD)) && !self.step_unchanged(model, e, flags) {
            affects = true;
            *first = (*first).min(e);
        }
        if flags.contains(ChangeFlags::OBSERVATION) && e > r && !self.step_unchanged(model, e - 1, flags) {
            affects = true;
            *first = (*first).min(e - 1);
        }
        affects
    }

    /// The live leaves of the root's subtree whose rollout met a region of `impact`, as
    /// (root entry, leaf), in increasing order.
    fn reached_rollouts<K: rstar::Point<Scalar = f64>>(&self, impact: &ChangeImpact<K>) -> Vec<(u32, u32)> {
        let entries = &self.histories.entries;
        self.paths.reached(&impact.regions).filter(|&l| entries[l as usize].qnode == NONE).filter_map(|l| self.root_entry(l).map(|r| (r, l))).collect()
    }

    /// The share of the sequences through the root that `impact` affects, estimated from
    /// `samples` of them drawn at random (with replacement), examined entry by entry as a
    /// revision would; 1 for a change that remaps the hidden state.
    pub(super) fn affected_share<M: ChangeableModel<State = S, Observation = O>>(&mut self, model: &M, impact: &ChangeImpact<M::SpatialKey>, samples: usize) -> f64 {
        if impact.remap {
            return 1.0;
        }
        let roots = self.particles(self.root);
        if roots.is_empty() || samples == 0 {
            return 0.0;
        }
        // Drawn from a copy of the generator: the tree then searches on as the handling that
        // `Auto` picks would (a reset or a revision without the estimate).
        let mut rng = self.rng.clone();
        let mut affected = 0;
        for _ in 0..samples {
            let r = roots[crate::rng::index(&mut rng, roots.len())];
            let (mut first, mut delete) = (u32::MAX, false);
            let end = self.histories.sequence_end(r);
            for e in r..=end {
                if first < e {
                    break;
                }
                self.examine(model, impact, r, e, &mut first, &mut delete);
            }
            let stale = !impact.regions.is_empty() && self.histories.entries[end as usize].qnode == NONE && self.paths.is_reached(end, &impact.regions);
            affected += usize::from(delete || first != u32::MAX || stale);
        }
        affected as f64 / samples as f64
    }

    /// Revises the histories of the root's subtree after a change (the model is the changed
    /// one). With `remap`, every sequence through the root is revised from its root entry with
    /// its state remapped.
    pub(super) fn revise<M: ChangeableModel<State = S, Observation = O>>(&mut self, model: &M, p: &Params, impact: &ChangeImpact<M::SpatialKey>) -> Result<Revision, ModelError> {
        let mut report = Revision::default();
        // (root entry, first entry to simulate again, delete?) of each affected sequence, in
        // increasing root-entry order.
        let mut plan: Vec<(u32, u32, bool)> = Vec::new();
        if impact.remap {
            let mut roots = self.particles(self.root);
            roots.sort_unstable();
            plan = roots.into_iter().map(|r| (r, r, false)).collect();
        }
        if !impact.regions.is_empty() {
            let (candidates, indexed) = self.candidate_entries(model, impact);
            report.flagged_entries = candidates.len();
            report.indexed_entries = indexed;
            // Sequences are contiguous in the arena, so the candidates' root entries never
            // decrease: a cursor finds each one's slot (new slots go at the end).
            let mut at = 0;
            for &e in &candidates {
                let r = self.root_entry(e).expect("candidates are in the subtree");
                while at < plan.len() && plan[at].0 < r {
                    at += 1;
                }
                if at == plan.len() || plan[at].0 != r {
                    plan.insert(at, (r, u32::MAX, false));
                }
                let slot = &mut plan[at];
                // Once a sequence is revised from before `e` (or deleted), nothing `e` does can
                // move that point, so it is not examined.
                if slot.1 < e {
                    continue;
                }
                let (_, first, delete) = slot;
                let affects = self.examine(model, impact, r, e, first, delete);
                report.affected_entries += usize::from(affects);
            }
            plan.retain(|&(_, first, delete)| delete || first != u32::MAX);
            let reached = self.reached_rollouts(impact);
            report.reached_rollouts = reached.len();
            plan = merge_reached(plan, &reached);
        }

        // Undo every affected sequence first, so that the new simulations see corrected values.
        let mut todo = Vec::with_capacity(plan.len());
        for &(r, first, delete) in &plan {
            let end = self.histories.sequence_end(r);
            self.backup(r, end, p.discount, -1);
            self.kill(r, end);
            report.undone_entries += (end - r + 1) as usize;
            if delete {
                report.deleted_sequences += 1;
            } else {
                todo.push((r, first, end));
            }
        }
        let mut counters = Counters::default();
        for (r, first, end) in todo {
            let root_state = if impact.remap && first == r {
                match model.remap_state(&self.histories.states[r as usize], &mut self.rng)? {
                    Some(s) => Some(s),
                    None => {
                        report.deleted_sequences += 1;
                        continue;
                    }
                }
            } else {
                None
            };
            report.revised_sequences += 1;
            // The unaffected prefix, from the root entry to the first affected entry.
            let mut copy = NONE;
            for i in r..=first {
                let old = self.histories.entries[i as usize];
                let state = match (&root_state, i == r) {
                    (Some(s), true) => s.clone(),
                    _ => self.histories.states[i as usize].clone(),
                };
                copy = self.push_entry(old.node, state, if i == r { START } else { 0 });
                let entry = &mut self.histories.entries[copy as usize];
                entry.qnode = old.qnode;
                entry.reward = old.reward;
            }
            let last = &mut self.histories.entries[copy as usize];
            let forced = last.qnode;
            last.qnode = NONE;
            last.flags &= !TERMINAL;
            let node = last.node;
            let new_start = copy - (first - r);
            if forced == NONE && self.nodes[node as usize].first_child == NONE && first == end {
                // A leaf whose estimate changed: value it again.
                let depth = (self.nodes[node as usize].depth - self.nodes[self.root as usize].depth) as usize;
                let (value, steps) = self.leaf_value(model, p, copy, depth)?;
                counters.model_steps += steps as u64;
                self.histories.entries[copy as usize].reward = value;
            } else {
                let forced = if p.keep_actions && forced != NONE { Some(forced) } else { None };
                self.extend(model, p, copy, forced, &mut counters)?;
            }
            let new_end = (self.histories.len() - 1) as u32;
            self.backup(new_start, new_end, p.discount, 1);
        }
        report.model_steps = counters.model_steps;
        Ok(report)
    }
}

/// The revision plan `plan` ((root entry, first entry to simulate again, delete?), in root-entry
/// order) with the sequences of the `reached` rollout leaves ((root entry, leaf), in order)
/// valued again from their leaf on, unless revised from earlier anyway.
fn merge_reached(plan: Vec<(u32, u32, bool)>, reached: &[(u32, u32)]) -> Vec<(u32, u32, bool)> {
    let mut out = Vec::with_capacity(plan.len() + reached.len());
    let mut reached = reached.iter().copied().peekable();
    for (r, first, delete) in plan {
        while let Some((s, leaf)) = reached.next_if(|&(s, _)| s < r) {
            out.push((s, leaf, false));
        }
        let leaf = reached.next_if(|&(s, _)| s == r).map_or(u32::MAX, |(_, leaf)| leaf);
        out.push((r, first.min(leaf), delete));
    }
    out.extend(reached.map(|(s, leaf)| (s, leaf, false)));
    out
}
