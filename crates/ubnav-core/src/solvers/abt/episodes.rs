//! The search: episodes from the root belief, extended by UCB1 through the tree, valued at new
//! leaves, and backed up along their sequence.
//!
//! An episode samples a state from the root belief, starts a new sequence at the root and
//! extends it by UCB1 through existing nodes until it reaches a new node (valued by the
//! heuristic or a rollout), a terminal step, the depth limit, or a state with no legal action;
//! then its return is backed up along the sequence. Undoing that back-up (for a revision) is the
//! same walk with the opposite sign.

use crate::error::ModelError;
use crate::rng;
use crate::pomdp::{ActionId, Pomdp};
use crate::solvers::SolverError;
use crate::solvers::search::{self, BudgetClock};

use super::histories::{NONE, START, TERMINAL};
use super::paths::PathBox;
use super::tree::{Params, Tree};
use crate::solvers::search::Counters;

/// The most entries an arena holds (indices are `u32`; some room is kept for one sequence).
const MAX_ENTRIES: usize = (u32::MAX - 1 - (1 << 16)) as usize;

impl<S: Clone, O: Clone + Eq> Tree<S, O> {
    /// Runs episodes from the root belief until the budget is spent.
    pub fn search<M: Pomdp<State = S, Observation = O>>(&mut self, model: &M, p: &Params, belief: &[S], mut clock: BudgetClock) -> Result<Counters, SolverError> {
        if belief.is_empty() {
            return Err(ModelError::EmptyBelief("the root belief has no particles".into()).into());
        }
        if self.nodes[self.root as usize].first_child == NONE {
            let state = belief[rng::uniform_index(&mut self.rng, belief.len())].clone();
            self.expand(model, p, self.root, &state)?;
        }
        if self.nodes[self.root as usize].num_children == 0 {
            return Err(SolverError::NoLegalAction);
        }
        let mut counters = Counters::default();
        loop {
            if self.histories.len() + p.horizon + 2 > MAX_ENTRIES {
                return Err(SolverError::InvalidConfig(format!("the history arena is full ({} entries): reset the solver", self.histories.len())));
            }
            self.episode(model, p, belief, &mut counters)?;
            counters.simulations += 1;
            if clock.should_stop(counters.simulations) {
                break;
            }
        }
        Ok(counters)
    }

    /// One episode: a new sequence from a root particle, extended and backed up.
    #[inline]
    pub fn episode<M: Pomdp<State = S, Observation = O>>(&mut self, model: &M, p: &Params, belief: &[S], counters: &mut Counters) -> Result<(), ModelError> {
        let state = belief[rng::uniform_index(&mut self.rng, belief.len())].clone();
        let first = self.push_entry(self.root, state, START);
        self.extend(model, p, first, None, counters)?;
        let last = (self.histories.len() - 1) as u32;
        self.backup(first, last, p.discount, 1);
        Ok(())
    }

    /// Extends the sequence whose last entry is `e` (it has a state and a node, no action yet):
    /// takes `forced` (an action node of e's node) first if given, then UCB1 actions, until a new
    /// node, a terminal step, the depth limit or a state without legal actions.
    #[inline]
    pub fn extend<M: Pomdp<State = S, Observation = O>>(&mut self, model: &M, p: &Params, mut e: u32, mut forced: Option<u32>, counters: &mut Counters) -> Result<(), ModelError> {
        let root_depth = self.nodes[self.root as usize].depth;
        let mut depth;
        let reached;
        loop {
            let node = self.histories.entries[e as usize].node;
            depth = (self.nodes[node as usize].depth - root_depth) as usize;
            if depth >= p.horizon {
                self.histories.entries[e as usize].reward = 0.0;
                reached = depth;
                break;
            }
            if self.nodes[node as usize].first_child == NONE {
                let state = self.histories.states[e as usize].clone();
                self.expand(model, p, node, &state)?;
            }
            if self.nodes[node as usize].num_children == 0 {
                self.histories.entries[e as usize].reward = 0.0;
                reached = depth;
                break;
            }
            let q = match forced.take() {
                Some(q) => q,
                None => self.select(node, p.exploration),
            };
            let action = self.actions[q as usize].action as ActionId;
            let step = model.step(&self.histories.states[e as usize], action, &mut self.rng)?;
            counters.model_steps += 1;
            let entry = &mut self.histories.entries[e as usize];
            entry.qnode = q;
            entry.reward = step.reward;
            if step.terminal {
                entry.flags |= TERMINAL;
                reached = depth + 1;
                depth += 1;
                break;
            }
            let (child, new) = self.child(node, q, step.observation);
            e = self.push_entry(child, step.state, 0);
            if new {
                depth += 1;
                let (value, steps) = self.leaf_value(model, p, e, depth)?;
                counters.model_steps += steps as u64;
                self.histories.entries[e as usize].reward = value;
                reached = depth + steps;
                break;
            }
        }
        counters.max_tree_depth = counters.max_tree_depth.max(depth);
        counters.max_depth = counters.max_depth.max(reached);
        Ok(())
    }

    /// The value estimate of entry `e`'s state, `depth` steps below the root: the heuristic
    /// when enabled and given, else a rollout's return (where it went is recorded); and the
    /// rollout's model steps.
    pub fn leaf_value<M: Pomdp<State = S, Observation = O>>(&mut self, model: &M, p: &Params, e: u32, depth: usize) -> Result<(f64, usize), ModelError> {
        let state = &self.histories.states[e as usize];
        if p.use_heuristic
            && let Some(value) = model.heuristic_value(state)?
        {
            return Ok((value, 0));
        }
        let mut path = PathBox::new();
        let out = search::rollout_visiting(model, p.rollout, state.clone(), depth, p.horizon, &mut self.rng, &mut self.scratch, |s| path.add(model, s))?;
        self.paths.record(e, &path);
        Ok((out.value, out.steps))
    }

    /// Adds (`sign` = 1) or removes (`sign` = −1) the returns of the entries `first..=last` of
    /// one sequence to or from their action nodes' statistics, and the visits.
    pub fn backup(&mut self, first: u32, last: u32, discount: f64, sign: i32) {
        let mut g = 0.0;
        for i in (first..=last).rev() {
            let entry = self.histories.entries[i as usize];
            if entry.qnode == NONE {
                g = entry.reward;
                continue;
            }
            g = entry.reward + discount * g;
            let q = &mut self.actions[entry.qnode as usize];
            let node = &mut self.nodes[entry.node as usize];
            if sign > 0 {
                q.visits += 1;
                q.total += g;
                node.visits += 1;
            } else {
                q.visits -= 1;
                q.total -= g;
                node.visits -= 1;
            }
        }
    }

}
