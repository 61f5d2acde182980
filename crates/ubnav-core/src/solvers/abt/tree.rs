//! The belief tree of one search thread: belief nodes, action nodes and observation edges in
//! arenas linked by `u32` indices, the histories that built it, and the search over it.
//!
//! A belief node holds its particles, the entries that reached it, as a list linked through the
//! entries (`Entry::next_particle`), its depth from the first root, and its action children
//! (contiguous, created on the second visit, one per legal action of the state that expanded
//! it). An action node keeps its visit count and the sum of the returns backed up through it
//! (its Q-value is the mean). Observation edges are the shared [`search::Edge`] lists.
//!
//! The search over it is in `episodes`.

use crate::error::ModelError;
use crate::pomdp::{ActionId, Pomdp};
use crate::rng::Rng;
use crate::solvers::SolverError;
use crate::solvers::search::{self, BudgetClock, Counters, Edge, Prior, RolloutPolicy, Scratch};
use crate::solvers::solver::SearchTree;

use super::histories::{DEAD, Entry, Histories, NONE, START};
use super::paths::RolloutPaths;

/// A belief node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct BeliefNode {
    /// Actions taken from this node by live entries (the sum of its action nodes' real visits).
    pub(super) visits: u32,
    /// The first action child, `NONE` while unexpanded.
    pub(super) first_child: u32,
    pub(super) num_children: u32,
    /// Steps from the first root.
    pub(super) depth: u32,
    /// Head of the particle list (entries at this node, newest first), `NONE` when empty.
    pub(super) particles: u32,
}

impl BeliefNode {
    pub const FRESH: BeliefNode = BeliefNode { visits: 0, first_child: NONE, num_children: 0, depth: 0, particles: NONE };
}

/// An action node: the statistics of taking `action` at a belief node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ActionNode {
    /// Sum of the backed-up returns (and of a prior's virtual returns).
    pub(super) total: f64,
    /// Visits (with a prior's virtual visits).
    pub(super) visits: u32,
    pub(super) action: u32,
    /// Head of the observation edges, `NONE` when empty.
    pub(super) first_edge: u32,
}

impl ActionNode {
    /// The Q-value estimate: the mean return.
    #[inline]
    pub(super) fn value(&self) -> f64 {
        if self.visits == 0 { 0.0 } else { self.total / f64::from(self.visits) }
    }
}

/// The settings of a search, resolved against the model.
#[derive(Debug, Clone, Copy, PartialEq)]
#[doc(hidden)]
pub struct Params {
    pub(super) exploration: f64,
    pub(super) discount: f64,
    pub(super) horizon: usize,
    pub(super) rollout: RolloutPolicy,
    pub(super) use_heuristic: bool,
    pub(super) prior: Option<Prior>,
    /// A revision simulates the first affected entry's old action again (else UCB1 chooses).
    pub(super) keep_actions: bool,
}

/// One thread's tree, histories, generator and buffers; aligned to two cache lines so that the
/// trees of different threads never share one.
#[derive(Debug)]
#[repr(align(128))]
#[doc(hidden)]
pub struct Tree<S, O> {
    pub(super) nodes: Vec<BeliefNode>,
    pub(super) actions: Vec<ActionNode>,
    pub(super) edges: Vec<Edge<O>>,
    pub(super) histories: Histories<S>,
    pub(super) root: u32,
    pub(super) scratch: Scratch,
    pub(super) rng: Rng,
    /// The spatial index over states for model changes (a `changes::StateIndex<K>`), built on
    /// the first change.
    pub(super) index: Option<Box<dyn std::any::Any + Send + Sync>>,
    /// Where the rollouts of the leaves went, for the changes.
    pub(super) paths: RolloutPaths,
}

impl<S: Clone, O: Clone + Eq> SearchTree<S, O, Params> for Tree<S, O> {
    fn new(rng: Rng, num_actions: usize) -> Self {
        Self {
            nodes: vec![BeliefNode::FRESH],
            actions: Vec::new(),
            edges: Vec::new(),
            histories: Histories { entries: Vec::new(), states: Vec::new() },
            root: 0,
            scratch: Scratch::new(num_actions),
            rng,
            index: None,
            paths: RolloutPaths::default(),
        }
    }

    /// An empty tree with a fresh root (the only way anything is ever deleted).
    fn reset(&mut self) {
        self.nodes.clear();
        self.nodes.push(BeliefNode::FRESH);
        self.actions.clear();
        self.edges.clear();
        self.histories.clear();
        self.root = 0;
        self.index = None;
        self.paths.clear();
    }

    fn search<M: Pomdp<State = S, Observation = O>>(&mut self, model: &M, params: &Params, belief: &[S], clock: BudgetClock) -> Result<Counters, SolverError> {
        Tree::search(self, model, params, belief, clock)
    }

    fn root_visits(&self) -> u64 {
        u64::from(self.nodes[self.root as usize].visits)
    }

    fn root_stats(&self) -> Vec<(ActionId, u64, f64)> {
        self.root_children().iter().map(|q| (q.action as ActionId, u64::from(q.visits), q.value())).collect()
    }

    fn sizes(&self) -> (usize, usize) {
        (self.nodes.len(), self.actions.len())
    }
}

impl<S: Clone, O: Clone + Eq> Tree<S, O> {
    pub(super) fn children(&self, node: u32) -> &[ActionNode] {
        let v = self.nodes[node as usize];
        if v.first_child == NONE { &[] } else { &self.actions[v.first_child as usize..(v.first_child + v.num_children) as usize] }
    }

    pub(super) fn root_children(&self) -> &[ActionNode] {
        self.children(self.root)
    }

    /// Appends an entry for `state` at `node` and puts it in the node's particle list.
    #[inline]
    pub(super) fn push_entry(&mut self, node: u32, state: S, flags: u8) -> u32 {
        let id = self.histories.entries.len() as u32;
        let head = &mut self.nodes[node as usize].particles;
        self.histories.entries.push(Entry { reward: 0.0, node, qnode: NONE, next_particle: *head, flags });
        self.histories.states.push(state);
        *head = id;
        id
    }

    /// The live entries at `node`, newest first.
    pub(super) fn particles(&self, node: u32) -> Vec<u32> {
        let mut out = Vec::new();
        let mut e = self.nodes[node as usize].particles;
        while e != NONE {
            let entry = &self.histories.entries[e as usize];
            if !entry.has(DEAD) {
                out.push(e);
            }
            e = entry.next_particle;
        }
        out
    }

    /// The action children of `node` for the tree actions of `state`, with the prior on the
    /// preferred ones.
    pub(super) fn expand<M: Pomdp<State = S, Observation = O>>(&mut self, model: &M, p: &Params, node: u32, state: &S) -> Result<(), ModelError> {
        model.tree_actions(state, &mut self.scratch.legal)?;
        if p.prior.is_some() {
            model.preferred_actions(state, &mut self.scratch.preferred)?;
        }
        let first = self.actions.len() as u32;
        for &action in &self.scratch.legal {
            model.check_action(action)?;
            let (visits, value) = match p.prior {
                Some(prior) if self.scratch.preferred.contains(&action) => (prior.visits, prior.value),
                _ => (0, 0.0),
            };
            self.actions.push(ActionNode { total: f64::from(visits) * value, visits, action: action as u32, first_edge: NONE });
        }
        let v = &mut self.nodes[node as usize];
        v.first_child = first;
        v.num_children = self.scratch.legal.len() as u32;
        Ok(())
    }

    /// The action node UCB1 picks at an expanded node with children.
    #[inline]
    pub(super) fn select(&self, node: u32, exploration: f64) -> u32 {
        let v = self.nodes[node as usize];
        let children = &self.actions[v.first_child as usize..(v.first_child + v.num_children) as usize];
        let i = search::select_ucb1(children, v.visits, exploration, |q| (q.value(), q.visits))
            .expect("select is only called on nodes with children");
        v.first_child + i as u32
    }

    /// The belief node after action node `q` (at `parent`) and `observation`, and whether it is
    /// new.
    #[inline]
    pub(super) fn child(&mut self, parent: u32, q: u32, observation: O) -> (u32, bool) {
        let mut head = self.actions[q as usize].first_edge;
        if let Some(child) = search::find_edge_to_front(&mut self.edges, &mut head, &observation) {
            self.actions[q as usize].first_edge = head;
            return (child, false);
        }
        let child = self.nodes.len() as u32;
        let depth = self.nodes[parent as usize].depth + 1;
        self.nodes.push(BeliefNode { depth, ..BeliefNode::FRESH });
        let edge = self.edges.len() as u32;
        self.edges.push(Edge { observation, child, next: head });
        self.actions[q as usize].first_edge = edge;
        (child, true)
    }

    /// The action node of `action` at the root, if the root has one.
    pub(super) fn root_action(&self, action: ActionId) -> Option<u32> {
        let v = self.nodes[self.root as usize];
        if v.first_child == NONE {
            return None;
        }
        let i = self.root_children().iter().position(|q| q.action as usize == action)?;
        Some(v.first_child + i as u32)
    }

    /// Marks the entries `first..=last` dead.
    pub(super) fn kill(&mut self, first: u32, last: u32) {
        for e in &mut self.histories.entries[first as usize..=last as usize] {
            e.flags |= DEAD;
        }
    }

    /// The entry of `e`'s sequence at the current root, when that sequence passes through the
    /// root (so `e` is in the root's subtree, at or below it) and `e` is live.
    pub(super) fn root_entry(&self, e: u32) -> Option<u32> {
        let entries = &self.histories.entries;
        let entry = &entries[e as usize];
        if entry.has(DEAD) {
            return None;
        }
        let (depth, root_depth) = (self.nodes[entry.node as usize].depth, self.nodes[self.root as usize].depth);
        let below = depth.checked_sub(root_depth)?;
        let r = e.checked_sub(below)?;
        if entries[r as usize + 1..=e as usize].iter().any(|x| x.has(START)) {
            return None;
        }
        (entries[r as usize].node == self.root).then_some(r)
    }

    /// The sequences starting at or after entry `from` (a sequence's first entry) that pass
    /// through the root, in arena order, each as its root entry and its last entry: one pass over
    /// that part of the arena (the root's particle list gives the root entries too, but
    /// following it jumps about the whole arena, a cache miss an entry).
    pub(super) fn sequences_through_root(&self, from: u32) -> Vec<(u32, u32)> {
        let len = self.histories.len() as u32;
        let mut out = Vec::new();
        let mut e = from;
        while e < len {
            let end = self.histories.sequence_end(e);
            out.extend(self.sequence_root_entry(e).map(|r| (r, end)));
            e = end + 1;
        }
        out
    }

    /// The entry at the current root of the sequence that starts at `start`, if it reaches it.
    fn sequence_root_entry(&self, start: u32) -> Option<u32> {
        let entries = &self.histories.entries;
        debug_assert!(entries[start as usize].has(START));
        let d0 = self.nodes[entries[start as usize].node as usize].depth;
        let r = start + self.nodes[self.root as usize].depth.checked_sub(d0)?;
        let inside = (r as usize) < entries.len() && (r == start || !entries[start as usize + 1..=r as usize].iter().any(|x| x.has(START)));
        (inside && entries[r as usize].node == self.root && !entries[r as usize].has(DEAD)).then_some(r)
    }

    /// Makes `node` the root; the whole tree is kept (see `compact` for dropping the past).
    pub(super) fn set_root(&mut self, node: u32) {
        self.root = node;
    }
}
