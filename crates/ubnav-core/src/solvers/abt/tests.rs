use std::collections::{BTreeMap, BTreeSet};

use super::histories::{NONE, START, TERMINAL};
use super::*;
use crate::changes::{AffectedRegion, ChangeFlags, ChangeImpact};
use crate::error::ModelError;
use crate::pomdp::Step;
use crate::rng::{self, Rng};
use crate::solvers::test_models::Chain;
use crate::solvers::Plan;

/// Ten steps, then the end; heuristic 42.
fn chain(actions: usize) -> Chain {
    Chain { actions, last: Some(9), heuristic: true }
}

fn chain_solver(actions: usize, simulations: u64) -> Abt<Chain> {
    let config = AbtConfig { budget: Budget::simulations(simulations), initial_particles: 1, ..AbtConfig::default() };
    Abt::new(chain(actions), config).unwrap()
}

#[test]
fn histories_and_backup_by_hand() {
    let mut abt = chain_solver(1, 1);
    abt.plan().unwrap();
    // Episode 1: e0 (root, s 0, action 0, r 1) → new node n1: e1 (s 1, heuristic 42).
    // Q(root, 0) = 1 + 0.5·42 = 22.
    let t = &abt.trees[0];
    assert_eq!(t.histories.len(), 2);
    let (e0, e1) = (t.histories.entries[0], t.histories.entries[1]);
    assert_eq!((e0.node, e0.reward, e0.flags), (0, 1.0, START));
    assert_eq!(t.actions[e0.qnode as usize].action, 0);
    assert_eq!((e1.node, e1.qnode, e1.reward, e1.flags), (1, NONE, 42.0, 0));
    assert_eq!(t.histories.states, vec![0, 1]);
    assert_eq!(t.histories.values(0, 1, 0.5), vec![22.0, 42.0]);
    assert_eq!((t.actions[0].visits, t.actions[0].value()), (1, 22.0));
    // Episode 2 goes through n1 (expanded now) to a new node n2: returns 22 at e3 (n1) and
    // 1 + 0.5·22 = 12 at e2 (root). Q(root, 0) = (22 + 12)/2 = 17, Q(n1, 0) = 22.
    abt.plan().unwrap();
    let t = &abt.trees[0];
    assert_eq!(t.histories.len(), 5);
    assert_eq!(t.histories.entries.iter().map(|e| e.node).collect::<Vec<_>>(), vec![0, 1, 0, 1, 2]);
    assert_eq!(t.histories.values(2, 4, 0.5), vec![12.0, 22.0, 42.0]);
    assert_eq!((t.histories.sequence_start(4), t.histories.sequence_end(2), t.histories.sequence_end(0)), (2, 4, 1));
    assert_eq!((t.actions[0].visits, t.actions[0].value()), (2, 17.0));
    assert_eq!((t.actions[1].visits, t.actions[1].value()), (1, 22.0));
    assert_eq!((t.nodes[0].visits, t.nodes[1].visits, t.nodes[2].visits), (2, 1, 0));
    // The particles of n1 are the entries that reached it, newest first.
    assert_eq!(t.particles(1), vec![3, 1]);
    assert_eq!(t.particles(0), vec![2, 0]);
    // Undoing the second episode restores the first one's statistics exactly.
    let mut t2 = Tree { index: None, ..clone_tree(t) };
    t2.backup(2, 4, 0.5, -1);
    assert_eq!((t2.actions[0].visits, t2.actions[0].value(), t2.actions[1].visits), (1, 22.0, 0));
}

fn clone_tree<S: Clone, O: Clone + Eq>(t: &Tree<S, O>) -> Tree<S, O> {
    Tree {
        nodes: t.nodes.clone(),
        actions: t.actions.clone(),
        edges: t.edges.clone(),
        histories: t.histories.clone(),
        root: t.root,
        scratch: t.scratch.clone(),
        rng: t.rng.clone(),
        index: None,
        paths: t.paths.clone(),
    }
}

#[test]
fn terminal_steps_end_the_sequence_with_their_reward() {
    // From state 9 the step is terminal: a sequence reaching it ends there, return = reward.
    let config = AbtConfig { budget: Budget::simulations(200), initial_particles: 1, ..AbtConfig::default() };
    let mut abt = Abt::with_belief(chain(1), config, ParticleBelief::new(vec![9])).unwrap();
    abt.plan().unwrap();
    let t = &abt.trees[0];
    assert!(t.histories.entries.iter().all(|e| e.has(TERMINAL) && e.has(START)));
    assert_eq!(t.histories.len(), 200);
    assert_eq!((t.actions[0].visits, t.actions[0].value()), (200, 1.0));
    assert_eq!(t.nodes.len(), 1, "no node after a terminal step");
}

/// Every action node's statistics equal the sum over the live entries that took it (plus a
/// prior's virtual visits): the back-up and its corrections are exact.
fn assert_consistent<S: Clone, O: Clone + Eq>(t: &Tree<S, O>, discount: f64) {
    let mut visits = vec![0u32; t.actions.len()];
    let mut totals = vec![0.0f64; t.actions.len()];
    let mut node_visits = vec![0u32; t.nodes.len()];
    let n = t.histories.len() as u32;
    let mut e = 0;
    while e < n {
        let end = t.histories.sequence_end(e);
        let values = t.histories.values(e, end, discount);
        for i in e..=end {
            let entry = t.histories.entries[i as usize];
            if entry.has(DEAD) || entry.qnode == NONE {
                continue;
            }
            visits[entry.qnode as usize] += 1;
            totals[entry.qnode as usize] += values[(i - e) as usize];
            node_visits[entry.node as usize] += 1;
        }
        e = end + 1;
    }
    for (q, a) in t.actions.iter().enumerate() {
        assert_eq!(a.visits, visits[q], "visits of action node {q}");
        assert!((a.total - totals[q]).abs() < 1e-6 * (1.0 + totals[q].abs()), "total of action node {q}: {} vs {}", a.total, totals[q]);
    }
    assert_eq!(t.nodes.iter().map(|v| v.visits).collect::<Vec<_>>(), node_visits);
}

/// A corridor of cells 0..=8, start at 2; left/right (slipping in place with probability 0.2),
/// −1 per step, +10 and the end at cell 8; observation: the cell's parity, flipped with
/// probability 0.1 (so the tree branches). Its changes act on one cell: a reward of −5 for steps
/// from it, a wall that stops moves out of it, a beacon that makes arriving there observed as 2,
/// lava that makes it impossible (moves into it bounce back).
#[derive(Debug, Clone, Default)]
struct Corridor {
    /// States have no place ([`Pomdp::place`]): every rollout counts as reached by a change.
    unplaced: bool,
    penalty: Option<i32>,
    wall: Option<i32>,
    beacon: Option<i32>,
    lava: Option<i32>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum CorridorChange {
    Penalty(i32),
    Wall(i32),
    Beacon(i32),
    Lava(i32),
}

impl Pomdp for Corridor {
    type State = i32;
    type Observation = u8;
    fn num_actions(&self) -> usize {
        2
    }
    fn discount(&self) -> f64 {
        0.9
    }
    fn reward_range(&self) -> (f64, f64) {
        (-5.0, 10.0)
    }
    fn sample_initial_state(&self, _rng: &mut Rng) -> Result<i32, ModelError> {
        Ok(2)
    }
    fn step(&self, s: &i32, a: ActionId, rng: &mut Rng) -> Result<Step<i32, u8>, ModelError> {
        let reward = if self.penalty == Some(*s) { -5.0 } else { -1.0 };
        let mut next = *s;
        if rng::uniform(rng) >= 0.2 && self.wall != Some(*s) {
            next = (s + if a == 1 { 1 } else { -1 }).clamp(0, 8);
        }
        if self.lava == Some(next) {
            next = *s;
        }
        let observation = if self.beacon == Some(next) {
            2
        } else {
            (next % 2) as u8 ^ u8::from(rng::uniform(rng) < 0.1)
        };
        if next == 8 {
            return Ok(Step { state: next, observation, reward: reward + 10.0, terminal: true });
        }
        Ok(Step { state: next, observation, reward, terminal: false })
    }
    fn place(&self, s: &i32, out: &mut [f64]) -> usize {
        if self.unplaced {
            return 0;
        }
        out[..2].copy_from_slice(&self.spatial_key(s));
        2
    }
}

impl ChangeableModel for Corridor {
    type Change = CorridorChange;
    type SpatialKey = [f64; 2];
    fn spatial_key(&self, s: &i32) -> [f64; 2] {
        [f64::from(*s), 0.0]
    }
    /// Cells two corridor cells wide; the constant second dimension undivided.
    fn index_cell(&self) -> Option<[f64; 2]> {
        Some([2.0, 0.0])
    }
    fn apply_change(&mut self, change: &CorridorChange) -> Result<ChangeImpact<[f64; 2]>, ModelError> {
        let (cell, flags) = match *change {
            CorridorChange::Penalty(c) => (self.penalty.insert(c), ChangeFlags::REWARD),
            CorridorChange::Wall(c) => (self.wall.insert(c), ChangeFlags::TRANSITION),
            CorridorChange::Beacon(c) => (self.beacon.insert(c), ChangeFlags::OBSERVATION),
            CorridorChange::Lava(c) => (self.lava.insert(c), ChangeFlags::DELETED),
        };
        let x = f64::from(*cell);
        Ok(ChangeImpact { regions: vec![AffectedRegion { min: [x - 0.25, 0.0], max: [x + 0.25, 0.0], flags }], remap: false })
    }
}

fn corridor_config(simulations: u64, seed: u64) -> AbtConfig {
    AbtConfig { budget: Budget::simulations(simulations), use_heuristic: false, initial_particles: 50, seed, ..AbtConfig::default() }
}

/// For each sequence through the root with an entry at `cell` (from the root on): its root
/// entry → (first entry to simulate again, or `None` when the sequence is deleted).
fn expected_revisions(t: &Tree<i32, u8>, cell: i32, kind: ChangeFlags) -> BTreeMap<u32, Option<u32>> {
    let mut out: BTreeMap<u32, Option<u32>> = BTreeMap::new();
    for e in 0..t.histories.len() as u32 {
        let Some(r) = t.root_entry(e) else { continue };
        if t.histories.states[e as usize] != cell {
            continue;
        }
        let first = if kind == ChangeFlags::DELETED {
            if e == r { None } else { Some(e - 1) }
        } else if kind == ChangeFlags::OBSERVATION {
            if e == r {
                continue;
            }
            Some(e - 1)
        } else {
            Some(e)
        };
        merge_first(&mut out, r, first);
    }
    // Leaves whose rollout passed through the cell are valued again.
    let x = f64::from(cell);
    let region = [AffectedRegion { min: [x - 0.25, 0.0], max: [x + 0.25, 0.0], flags: kind }];
    for leaf in t.paths.reached(&region) {
        if let Some(r) = t.root_entry(leaf) {
            merge_first(&mut out, r, Some(leaf));
        }
    }
    out
}

/// Records that sequence `r` is revised from `first` (`None`: deleted), keeping the earliest.
fn merge_first(out: &mut BTreeMap<u32, Option<u32>>, r: u32, first: Option<u32>) {
    let slot = out.entry(r).or_insert(first);
    *slot = match (*slot, first) {
        (None, _) | (_, None) => None,
        (Some(a), Some(b)) => Some(a.min(b)),
    };
}

#[test]
fn each_change_kind_revises_exactly_the_affected_entries() {
    let changes = [CorridorChange::Penalty(3), CorridorChange::Wall(4), CorridorChange::Beacon(3), CorridorChange::Lava(3)];
    for (i, (change, keep)) in changes.into_iter().flat_map(|c| [(c, false), (c, true)]).enumerate() {
        let config = AbtConfig { keep_actions_on_revision: keep, ..corridor_config(1200, i as u64) };
        let mut abt = Abt::new(Corridor::default(), config).unwrap();
        abt.plan().unwrap();
        // Move down one step so that the revision has a past to leave alone.
        let root_action = abt.plan().unwrap().action;
        let observation = abt.trees[0].particles(abt.trees[0].root).iter().find_map(|&e| {
            let t = &abt.trees[0];
            let entry = t.histories.entries[e as usize];
            (t.actions[entry.qnode as usize].action as usize == root_action && !entry.has(TERMINAL)).then(|| {
                let child = t.histories.entries[e as usize + 1].node;
                t.edges.iter().find(|edge| edge.child == child).unwrap().observation
            })
        });
        abt.update(root_action, &observation.unwrap()).unwrap();
        abt.plan().unwrap();
        let t = &abt.trees[0];
        let kind = match change {
            CorridorChange::Penalty(_) => ChangeFlags::REWARD,
            CorridorChange::Wall(_) => ChangeFlags::TRANSITION,
            CorridorChange::Beacon(_) => ChangeFlags::OBSERVATION,
            CorridorChange::Lava(_) => ChangeFlags::DELETED,
        };
        let cell = match change {
            CorridorChange::Penalty(c) | CorridorChange::Wall(c) | CorridorChange::Beacon(c) | CorridorChange::Lava(c) => c,
        };
        let flagged = (0..t.histories.len() as u32).filter(|&e| t.root_entry(e).is_some() && t.histories.states[e as usize] == cell).count();
        let expected = expected_revisions(t, cell, kind);
        let before = clone_tree(t);
        let old_len = before.histories.len() as u32;
        let report = abt.apply_change(&change).unwrap();
        let t = &abt.trees[0];
        assert!(flagged > 0 && !expected.is_empty(), "{change:?}: the test needs affected entries");
        assert_eq!(report.flagged_entries, flagged, "{change:?}");
        assert_eq!(report.deleted_sequences, expected.values().filter(|f| f.is_none()).count(), "{change:?}");
        assert_eq!(report.revised_sequences, expected.values().filter(|f| f.is_some()).count(), "{change:?}");
        // Exactly the affected sequences, from their root entry on, died; nothing else did.
        let mut killed = BTreeSet::new();
        for &r in expected.keys() {
            killed.extend(r..=before.histories.sequence_end(r));
        }
        for e in 0..old_len {
            let was = before.histories.entries[e as usize].has(DEAD);
            let is = t.histories.entries[e as usize].has(DEAD);
            assert_eq!(is, was || killed.contains(&e), "{change:?}: entry {e}");
        }
        assert_eq!(report.undone_entries, killed.len());
        // The rewritten sequences keep the unaffected prefix and the first affected entry's
        // state (and its action with `keep_actions_on_revision`), in root-entry order.
        let mut e = old_len;
        for (r, first) in expected.iter().filter_map(|(&r, &f)| f.map(|f| (r, f))) {
            assert!(t.histories.entries[e as usize].has(START));
            let end = t.histories.sequence_end(e);
            for i in r..=first {
                let (old, new) = (before.histories.entries[i as usize], t.histories.entries[(e + i - r) as usize]);
                assert_eq!((old.node, before.histories.states[i as usize]), (new.node, t.histories.states[(e + i - r) as usize]), "{change:?}");
                if i < first || (keep && old.qnode != NONE) {
                    assert_eq!(old.qnode, new.qnode, "{change:?}");
                }
                if i < first {
                    assert_eq!(old.reward, new.reward, "{change:?}");
                }
            }
            e = end + 1;
        }
        assert_eq!(e, t.histories.len() as u32);
        assert_consistent(&before, 0.9);
        // The whole tree's statistics are those of its live sequences, except above the root
        // (the past, not revised): check the subtree by building it from the live histories.
        let t = clone_tree(&abt.trees[0]);
        check_subtree_consistent(&t, 0.9);
        // After the change the affected cell's new behaviour is in the stored histories.
        for e in old_len..t.histories.len() as u32 {
            let entry = t.histories.entries[e as usize];
            let s = t.histories.states[e as usize];
            match change {
                CorridorChange::Lava(c) => assert_ne!(s, c),
                CorridorChange::Penalty(c) if s == c && entry.qnode != NONE => assert_eq!(entry.reward, -5.0),
                CorridorChange::Wall(c) if s == c && entry.qnode != NONE && !entry.has(TERMINAL) => {
                    assert_eq!(t.histories.states[e as usize + 1], c)
                }
                _ => {}
            }
        }
        abt.plan().unwrap();
    }
}

/// A change where only rollouts went (beyond every stored entry) values exactly the leaves of
/// those rollouts again; without places, every rollout leaf is valued again.
#[test]
fn a_change_only_rollouts_reached_values_their_leaves_again() {
    for unplaced in [false, true] {
        // A shallow tree (few episodes) whose rollouts run on to the far end.
        let mut abt = Abt::new(Corridor { unplaced, ..Corridor::default() }, corridor_config(40, 3)).unwrap();
        abt.plan().unwrap();
        let t = &abt.trees[0];
        let stored = |c: i32| (0..t.histories.len()).any(|e| t.histories.states[e] == c);
        let cell = (3..8).rev().find(|&c| !stored(c)).expect("a cell no stored entry reached");
        let leaves: Vec<u32> = (0..t.histories.len() as u32).filter(|&e| t.histories.entries[e as usize].qnode == NONE && !t.histories.entries[e as usize].has(TERMINAL)).collect();
        let x = f64::from(cell);
        let region = [AffectedRegion { min: [x - 0.25, 0.0], max: [x + 0.25, 0.0], flags: ChangeFlags::REWARD }];
        let reached: Vec<u32> = t.paths.reached(&region).collect();
        let expected = if unplaced { leaves.clone() } else { reached.clone() };
        assert!(!expected.is_empty() && (unplaced || expected.len() < leaves.len()), "cell {cell}: {} of {} leaves", expected.len(), leaves.len());
        assert!(t.histories.entries.iter().all(|e| !e.has(DEAD)));
        let report = abt.apply_change(&CorridorChange::Penalty(cell)).unwrap();
        assert_eq!((report.flagged_entries, report.reached_rollouts, report.revised_sequences), (0, expected.len(), expected.len()), "cell {cell}, unplaced {unplaced}");
        // Exactly the reached leaves' sequences were rewritten.
        let t = &abt.trees[0];
        for &leaf in &leaves {
            assert_eq!(t.histories.entries[leaf as usize].has(DEAD), expected.binary_search(&leaf).is_ok(), "leaf {leaf}");
        }
        check_subtree_consistent(&clone_tree(t), 0.9);
    }
}

/// The statistics of the action nodes in the root's subtree equal the sums over the live
/// entries of the sequences through the root.
fn check_subtree_consistent<S: Clone, O: Clone + Eq>(t: &Tree<S, O>, discount: f64) {
    let mut visits: BTreeMap<u32, u32> = BTreeMap::new();
    let mut totals: BTreeMap<u32, f64> = BTreeMap::new();
    for r in t.particles(t.root) {
        let end = t.histories.sequence_end(r);
        let values = t.histories.values(r, end, discount);
        for i in r..=end {
            let entry = t.histories.entries[i as usize];
            if entry.qnode != NONE {
                *visits.entry(entry.qnode).or_default() += 1;
                *totals.entry(entry.qnode).or_default() += values[(i - r) as usize];
            }
        }
    }
    for (&q, &v) in &visits {
        assert_eq!(t.actions[q as usize].visits, v, "visits of action node {q}");
        let (a, b) = (t.actions[q as usize].total, totals[&q]);
        assert!((a - b).abs() < 1e-6 * (1.0 + b.abs()), "total of action node {q}: {a} vs {b}");
    }
    let root_visits: u32 = t.root_children().iter().map(|q| q.visits).sum();
    assert_eq!(root_visits, t.nodes[t.root as usize].visits);
}

#[test]
fn the_index_finds_what_a_scan_finds() {
    let mut abt = Abt::new(Corridor::default(), corridor_config(2000, 3)).unwrap();
    abt.plan().unwrap();
    let model = Corridor::default();
    for region in [[2.5, 4.5], [-1.0, 0.5], [3.0, 3.0]] {
        let impact = ChangeImpact { regions: vec![AffectedRegion { min: [region[0], 0.0], max: [region[1], 0.0], flags: ChangeFlags::TRANSITION }], remap: false };
        let (flagged, _) = abt.trees[0].candidate_entries(&model, &impact);
        let t = &abt.trees[0];
        let scan: Vec<u32> = (0..t.histories.len() as u32)
            .filter(|&e| t.root_entry(e).is_some() && (region[0]..=region[1]).contains(&f64::from(t.histories.states[e as usize])))
            .collect();
        assert_eq!(flagged, scan, "{region:?}");
        // New entries are indexed at the next use.
        abt.plan().unwrap();
    }
}

/// The grid's candidates for a box hold every key inside it, whatever the cells, with and
/// without dividing a dimension.
#[test]
fn grid_candidates_cover_every_key_in_the_box() {
    let mut rng = rng::seeded(5);
    let keys: Vec<[f64; 3]> = (0..2000).map(|_| std::array::from_fn(|_| 10.0 * rng::uniform(&mut rng) - 5.0)).collect();
    for cell in [None, Some([0.7, 1.3, f64::INFINITY]), Some([0.05, 0.05, 0.05])] {
        let mut index = StateIndex::new(cell);
        let mut last = None;
        for (e, k) in keys.iter().enumerate() {
            index.insert(e as u32, *k, &mut last);
        }
        assert_eq!(index.len(), keys.len());
        for _ in 0..50 {
            let a: [f64; 3] = std::array::from_fn(|_| 12.0 * rng::uniform(&mut rng) - 6.0);
            let b: [f64; 3] = std::array::from_fn(|i| a[i] + 3.0 * rng::uniform(&mut rng));
            let found: BTreeSet<u32> = index.candidates(&a, &b).collect();
            let inside = (0..keys.len() as u32).filter(|&e| (0..3).all(|i| (a[i]..=b[i]).contains(&keys[e as usize][i])));
            for e in inside {
                assert!(found.contains(&e), "{cell:?}: key {:?} in [{a:?}, {b:?}] missed", keys[e as usize]);
            }
        }
    }
}

#[test]
fn reset_on_change_discards_the_tree() {
    let mut config = corridor_config(1000, 1);
    config.changes = ChangeHandling::Reset;
    let mut abt = Abt::new(Corridor::default(), config).unwrap();
    abt.plan().unwrap();
    let report = abt.apply_change(&CorridorChange::Wall(3)).unwrap();
    assert!(report.reset);
    assert_eq!(abt.tree_stats().entries, 0);
    assert_eq!(abt.root_visits(), 0);
    assert_eq!(abt.model().wall, Some(3));
    abt.plan().unwrap();
}

#[test]
fn an_impossible_root_belief_is_an_error() {
    let mut abt = Abt::new(Corridor::default(), corridor_config(200, 1)).unwrap();
    abt.plan().unwrap();
    // Every particle is at the start cell 2.
    let err = abt.apply_change(&CorridorChange::Lava(2)).unwrap_err();
    assert!(matches!(err, SolverError::Model(ModelError::EmptyBelief(_))), "{err:?}");
}

#[test]
fn the_tree_is_kept_across_steps() {
    let mut abt = Abt::new(Corridor::default(), AbtConfig { drop_past: false, ..corridor_config(3000, 5) }).unwrap();
    let plan = abt.plan().unwrap();
    let t = &abt.trees[0];
    let q = t.root_action(plan.action).unwrap();
    // The most visited observation after the chosen action.
    let mut best = (0, 0u8, 0u32);
    let mut e = t.actions[q as usize].first_edge;
    while e != NONE {
        let edge = &t.edges[e as usize];
        let v = t.nodes[edge.child as usize].visits;
        if v >= best.2 {
            best = (edge.child, edge.observation, v);
        }
        e = edge.next;
    }
    let (child, observation, child_visits) = best;
    let child_particles = t.particles(child).len();
    let entries = t.histories.len();
    assert!(child_visits > 100);
    let report = abt.update(plan.action, &observation).unwrap();
    assert!(report.node_in_tree);
    assert_eq!(report.reused, child_particles);
    // The new root is the old child, with its episodes: nothing was rebuilt or deleted.
    assert_eq!(abt.trees[0].root, child);
    assert_eq!(abt.root_visits(), u64::from(child_visits));
    assert_eq!(abt.tree_stats().entries, entries);
    // The belief is the states of the entries at the new root (then topped up).
    let root_states: Vec<i32> = abt.trees[0].particles(child).iter().map(|&e| abt.trees[0].histories.states[e as usize]).collect();
    assert_eq!(&abt.belief().particles()[..child_particles], &root_states[..]);
    // Searching goes on from there, adding to the kept episodes.
    let plan = abt.plan().unwrap();
    assert_eq!(abt.root_visits(), u64::from(child_visits) + 3000);
    assert_eq!(plan.stats.actions.iter().map(|a| a.visits).sum::<u64>(), u64::from(child_visits) + 3000);
    assert_consistent(&abt.trees[0], 0.9);
}

/// Dropping the past changes nothing but memory: a solver that compacts plans, updates and
/// revises exactly as its twin that keeps everything, while storing only the root's subtree.
#[test]
fn dropping_the_past_keeps_every_plan_and_revision() {
    for threads in [1, 2] {
        let solver = |drop_past| Abt::new(Corridor::default(), AbtConfig { drop_past, threads, ..corridor_config(1500, 4) }).unwrap();
        let (mut kept, mut dropped) = (solver(false), solver(true));
        let mut world = rng::seeded(9);
        let mut state = 0;
        let mut compactions = 0;
        for step in 0..6 {
            let (a, b) = (kept.plan().unwrap(), dropped.plan().unwrap());
            assert_eq!((a.action, &a.stats.actions, a.stats.simulations, a.stats.model_steps), (b.action, &b.stats.actions, b.stats.simulations, b.stats.model_steps), "step {step}");
            if step == 2 {
                let (x, y) = (kept.apply_change(&CorridorChange::Wall(3)).unwrap(), dropped.apply_change(&CorridorChange::Wall(3)).unwrap());
                assert_eq!((x.flagged_entries, x.revised_sequences, x.model_steps), (y.flagged_entries, y.revised_sequences, y.model_steps));
            }
            let s = kept.model().step(&state, a.action, &mut world).unwrap();
            if s.terminal {
                break;
            }
            state = s.state;
            let entries = dropped.tree_stats().entries;
            assert_eq!(kept.update(a.action, &s.observation).unwrap(), dropped.update(a.action, &s.observation).unwrap());
            assert_eq!(kept.belief().particles(), dropped.belief().particles());
            assert_eq!(kept.root_visits(), dropped.root_visits());
            let stats = dropped.tree_stats();
            if stats.entries < entries {
                compactions += 1;
                // Only the root's subtree is left, every entry live, its statistics exact.
                assert_eq!(stats.dead_entries, 0);
                for t in &dropped.trees {
                    assert_eq!(t.root, 0);
                    assert_consistent(t, 0.9);
                }
            }
        }
        assert!(compactions > 0, "threads {threads}: the test needs a compaction");
        assert!(dropped.tree_stats().entries < kept.tree_stats().entries);
    }
}

#[test]
fn an_unseen_observation_creates_the_child_and_keeps_the_tree() {
    let mut abt = Abt::new(Corridor::default(), corridor_config(500, 2)).unwrap();
    abt.plan().unwrap();
    let entries = abt.tree_stats().entries;
    // Observation 7 never happens; the belief is rebuilt by rejection (impossible here) →
    // depleted, and the solver stays where it was.
    let err = abt.update(1, &7).unwrap_err();
    assert!(matches!(err, SolverError::BeliefDepleted { .. }));
    assert_eq!(abt.tree_stats().entries, entries);
    abt.plan().unwrap();
}

fn comparable(plan: &Plan) -> (ActionId, Vec<search::ActionStats>, u64, u64, usize, usize) {
    let s = &plan.stats;
    (plan.action, s.actions.clone(), s.simulations, s.model_steps, s.belief_nodes, s.action_nodes)
}

#[test]
fn same_seed_same_plans_updates_and_revisions() {
    for threads in [1, 2] {
        let run = || {
            let config = AbtConfig { threads, ..corridor_config(2000, 11) };
            let mut abt = Abt::new(Corridor::default(), config).unwrap();
            let mut out = Vec::new();
            let mut world = rng::seeded(3);
            let mut state = 2;
            for step in 0..4 {
                let plan = abt.plan().unwrap();
                out.push(format!("{:?}", comparable(&plan)));
                if step == 1 {
                    out.push(format!("{:?}", abt.apply_change(&CorridorChange::Wall(4)).map(|r| (r.flagged_entries, r.revised_sequences, r.model_steps))));
                }
                let s = abt.model().step(&state, plan.action, &mut world).unwrap();
                if s.terminal {
                    break;
                }
                state = s.state;
                out.push(format!("{:?}", abt.update(plan.action, &s.observation).unwrap()));
                out.push(format!("{:?}", abt.belief().particles()));
            }
            out
        };
        assert_eq!(run(), run(), "threads {threads}");
    }
}

#[test]
fn threads_split_the_budget_and_merge_the_root() {
    let config = AbtConfig { threads: 2, ..corridor_config(3001, 1) };
    let mut abt = Abt::new(Corridor::default(), config).unwrap();
    let plan = abt.plan().unwrap();
    assert_eq!(plan.stats.simulations, 3001);
    assert_eq!(plan.stats.threads, 2);
    assert_eq!(plan.stats.actions.iter().map(|a| a.visits).sum::<u64>(), 3001);
    assert_eq!(abt.root_visits(), 3001);
}

#[test]
fn invalid_configurations_are_rejected() {
    let bad = |c: AbtConfig| Abt::new(Corridor::default(), c).unwrap_err();
    assert!(matches!(bad(AbtConfig { threads: 0, ..AbtConfig::default() }), SolverError::InvalidConfig(_)));
    assert!(matches!(bad(AbtConfig { threads: 100_000, ..AbtConfig::default() }), SolverError::InvalidConfig(m) if m.contains("from 1 to 256")));
    assert!(matches!(bad(AbtConfig { initial_particles: 0, ..AbtConfig::default() }), SolverError::InvalidConfig(_)));
    assert!(matches!(bad(AbtConfig { exploration: Some(f64::NAN), ..AbtConfig::default() }), SolverError::InvalidConfig(_)));
    assert!(matches!(bad(AbtConfig { budget: Budget { time: None, simulations: None }, ..AbtConfig::default() }), SolverError::InvalidConfig(_)));
}

#[test]
fn the_deadline_is_honoured() {
    let config = AbtConfig { budget: Budget::time(std::time::Duration::from_millis(30)), ..corridor_config(1, 1) };
    let mut abt = Abt::new(Corridor::default(), config).unwrap();
    // A loaded machine may deschedule the search: retry once before failing.
    let ok = (0..2).any(|_| {
        let plan = abt.plan().unwrap();
        plan.stats.elapsed < std::time::Duration::from_millis(60) && plan.stats.simulations > 10
    });
    assert!(ok);
}

#[test]
fn rocksample_with_the_mdp_heuristic_samples_and_exits() {
    use crate::models::rocksample::{RockSample, RockSampleConfig};
    let model = RockSample::new(RockSampleConfig::new(7, 8)).unwrap();
    // Few particles reach a root's child at this budget; a low minimum keeps the particles that
    // reinvigoration makes (local transforms, each flip conditioned on every check of its rock)
    // a small share of the belief, so that the test measures the search rather than them.
    let mut config = AbtConfig { budget: Budget::simulations(4000), exploration: Some(5.0), seed: 2, ..AbtConfig::default() };
    config.reinvigoration.min_particles = 50;
    let mut abt = Abt::new(&model, config).unwrap();
    let r = crate::evaluation::run_episode(&mut abt, 1000, 100, 3).unwrap();
    assert!(r.terminal, "{r:?}");
    assert!(r.discounted_return > 5.0, "{r:?}");
}

#[test]
fn memory_per_entry_is_reported() {
    let mut abt = chain_solver(2, 100);
    abt.plan().unwrap();
    let s = abt.tree_stats();
    assert!(s.entries > 100 && s.bytes_per_entry() >= 24.0 + 4.0, "{s:?}");
    assert_eq!(size_of::<histories::Entry>(), 24);
}

/// `Auto` estimates the share of the root's sequences a change affects close to the share a
/// full revision finds, and resets for a change across most of the tree, revises otherwise.
#[test]
fn auto_resets_for_a_change_across_the_tree_and_revises_a_local_one() {
    for (change, expect_reset) in [(CorridorChange::Penalty(2), true), (CorridorChange::Penalty(0), false)] {
        let mut auto = Abt::new(Corridor::default(), AbtConfig { changes: ChangeHandling::Auto, ..corridor_config(3000, 5) }).unwrap();
        let mut revise = Abt::new(Corridor::default(), corridor_config(3000, 5)).unwrap();
        auto.plan().unwrap();
        revise.plan().unwrap();
        let sequences = revise.trees[0].particles(revise.trees[0].root).len() as f64;
        let full = revise.apply_change(&change).unwrap();
        let exact = (full.revised_sequences + full.deleted_sequences) as f64 / sequences;
        let report = auto.apply_change(&change).unwrap();
        let share = report.affected_share.expect("auto estimates the share");
        assert!((share - exact).abs() < 0.15, "{change:?}: estimated {share}, revision found {exact}");
        assert_eq!(report.reset, expect_reset, "{change:?}: share {share}");
        assert_eq!(report.revised_sequences == 0, expect_reset, "{change:?}");
        assert_eq!(auto.root_visits() == 0, expect_reset);
        // Then it searches exactly as the handling it picked.
        let mut picked = if expect_reset { Abt::new(Corridor::default(), AbtConfig { changes: ChangeHandling::Reset, ..corridor_config(3000, 5) }).unwrap() } else { revise };
        if expect_reset {
            picked.plan().unwrap();
            picked.apply_change(&change).unwrap();
        }
        let (a, b) = (auto.plan().unwrap(), picked.plan().unwrap());
        assert_eq!((a.action, a.stats.model_steps, auto.root_actions()), (b.action, b.stats.model_steps, picked.root_actions()), "{change:?}");
    }
}
