//! ABT: the Adaptive Belief Tree (Kurniawati & Yadav 2013), as in the TAPIR toolkit (Klimenko,
//! Song & Kurniawati 2014).
//!
//! ABT is a Monte-Carlo tree search over belief nodes that keeps every episode it simulates: each
//! is a history sequence of entries (state, action, observation, reward) (module `histories`), whose
//! states live in a pool; a belief node's particles are the entries that reached it; action nodes
//! keep visit counts and mean returns (module `tree`); actions are chosen by UCB1; a new leaf is
//! valued by the model's heuristic (when it has one and [`AbtConfig::use_heuristic`] is on) or a
//! rollout; the return is backed up along the sequence (module `episodes`).
//!
//! **Re-use across steps.** After the real action and observation the matching child becomes the
//! root and its whole subtree is kept (nothing in it is deleted or rebuilt): its statistics and
//! the histories through it stay, and search goes on from it. The
//! root belief is the states of the entries at the new root, topped up as in POMCP (the model's
//! local transforms, rejection sampling, importance resampling: [`search::reinvigorate`]). New
//! episodes sample their first state from that belief (fixed for the step, so that a state drawn
//! twice is not made more likely by the entries it left at the root).
//!
//! **Re-use across model changes.** For a model implementing [`ChangeableModel`],
//! [`Abt::apply_change`] changes the model and revises the stored histories it affects instead
//! of discarding the tree ([`changes`]); [`ChangeHandling::Reset`] discards it instead, for
//! comparison. Choices made here:
//! - only the current root's subtree is revised: entries above the root are the past;
//! - an affected sequence is rewritten from the root: the unaffected prefix is copied, the rest
//!   simulated again from the first affected entry, whose action UCB1 chooses anew (the old
//!   choice may lead into the change; [`AbtConfig::keep_actions_on_revision`] keeps it, as
//!   TAPIR's history corrector does);
//! - a model that can replay a stored step with the same random draws
//!   ([`ChangeableModel::step_unchanged`], the UAV model can) spares the flagged steps that the
//!   change does not alter, as TAPIR does with stored transition parameters;
//! - a leaf valued by a rollout is valued again when the box its rollout's states span (module
//!   `paths`, from the model's [`Pomdp::place`]) meets a region of the change: rollouts are not
//!   stored (as in TAPIR, which keeps their old returns), and a rollout that crossed the change
//!   would otherwise keep an outdated value; a model without places has every rollout valued
//!   again;
//! - the spatial index (a hashed grid with the model's [`ChangeableModel::index_cell`]) is
//!   built at the first change and brought up to date at the next ones, so searching pays
//!   nothing for it; a revision replays a sequence's flagged steps only up to its first
//!   affected one.
//!
//! # Threads and determinism
//! With `threads = T > 1` the search is root-parallel, as POMCP's: T trees, each with its own
//! histories and a generator seeded from `(seed, t)`, grow from the shared root belief; the
//! simulation budget is split; root statistics are merged (visits summed, values visit-weighted);
//! after an update every tree moves to its own child and the new belief pools their particles;
//! a change revises every tree. The same seed, thread count and simulation budget give the same
//! plans, statistics, beliefs and revisions.
//!
//! # Memory
//! Every step of every episode is stored: an entry is 24 bytes plus the state (and the belief,
//! action and edge records, shared by the entries of a node). [`Abt::tree_stats`] reports the total.
//! The part above the root, which nothing visits again, is dropped after an update once it is
//! half of the store ([`AbtConfig::drop_past`], module `compact`): revised-away entries go with
//! it, and the next searches reuse the room, so that memory stays bounded by what one step's
//! search and the kept subtree need rather than growing with the mission.

pub mod changes;
mod compact;
mod histories;
mod episodes;
mod paths;
mod tree;

use std::time::{Duration, Instant};

use crate::belief::ParticleBelief;
use crate::changes::{ChangeableModel, changed_particles};
use crate::pomdp::{ActionId, Pomdp};

pub use changes::StateIndex;

use super::SolverError;
use super::search::{self, Budget, DepthRule, Prior, Reinvigoration, RolloutPolicy, UpdateReport};
use super::solver::{Search, SearchTree, Solver, search_config};
use histories::{DEAD, Entry};
use tree::{ActionNode, BeliefNode, Params, Tree};

/// What [`Abt::apply_change`] does with the tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ChangeHandling {
    /// Revise the affected histories and their values (ABT).
    #[default]
    Revise,
    /// Discard the tree and start again from the (filtered) root belief.
    Reset,
    /// Revise when at most [`AUTO_REVISE_SHARE`] of the sequences through the root are affected
    /// (estimated from [`AUTO_SAMPLES`] of them), else reset: a change that touches most of the
    /// tree costs about as many simulations to revise as the tree took to grow, and a rebuild
    /// needs fewer to decide well again.
    Auto,
}

/// [`ChangeHandling::Auto`] revises up to this share of affected sequences through the root.
pub const AUTO_REVISE_SHARE: f64 = 0.5;
/// Sequences through the root [`ChangeHandling::Auto`] examines to estimate that share (±3%
/// standard error at a half).
pub const AUTO_SAMPLES: usize = 256;

/// ABT's settings. `Default`: TAPIR's defaults where they are problem-independent — the model's
/// heuristic at new leaves (else uniform random rollouts), UCB1 with `c = r_max − r_min` (TAPIR
/// sets c per problem: 5 for RockSample, 10 for Tag), depth until `γ^d < 0.01` (90 steps at
/// γ = 0.95, TAPIR's `maximumDepth`), at least 1000 particles at a new root.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AbtConfig {
    pub budget: Budget,
    /// The UCB1 exploration constant; `None`: `r_max − r_min` of the model's reward range.
    pub exploration: Option<f64>,
    pub depth: DepthRule,
    pub rollout: RolloutPolicy,
    /// At a new leaf, use the model's `heuristic_value` (when it gives one) instead of a rollout.
    pub use_heuristic: bool,
    /// Virtual visits and value for the model's preferred actions at expansion.
    pub preferred_prior: Option<Prior>,
    /// Particles drawn from the model's initial belief by [`Abt::new`].
    pub initial_particles: usize,
    pub reinvigoration: Reinvigoration,
    pub changes: ChangeHandling,
    /// When revising a sequence, take the first affected entry's old action again (as TAPIR's
    /// history corrector does) instead of letting UCB1 choose it anew. Off by default: the old
    /// choice may lead straight into the change, and re-chosen actions let the mean Q-values
    /// recover sooner.
    pub keep_actions_on_revision: bool,
    /// After an update, drop the nodes and entries above the new root (never visited again)
    /// once they are at least half of the stored entries, so that memory follows the policy in
    /// use. Off: everything stays until a reset (TAPIR's default, without `pruneEveryStep`).
    pub drop_past: bool,
    /// Root-parallel search threads (each grows its own tree; the roots are merged).
    pub threads: usize,
    pub seed: u64,
}

impl Default for AbtConfig {
    fn default() -> Self {
        Self {
            budget: Budget::simulations(10_000),
            exploration: None,
            depth: DepthRule::default(),
            rollout: RolloutPolicy::Uniform,
            use_heuristic: true,
            preferred_prior: None,
            initial_particles: 1000,
            reinvigoration: Reinvigoration::default(),
            changes: ChangeHandling::Revise,
            keep_actions_on_revision: false,
            drop_past: true,
            threads: 1,
            seed: 0,
        }
    }
}

/// What [`Abt::apply_change`] did, summed over threads.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChangeReport {
    /// Whether the tree was discarded ([`ChangeHandling::Reset`], or [`ChangeHandling::Auto`]
    /// for a change affecting most of it).
    pub reset: bool,
    /// [`ChangeHandling::Auto`]'s estimate of the share of the root's sequences affected.
    pub affected_share: Option<f64>,
    /// Live entries of the root's subtree whose spatial key lies in a region of the change.
    pub flagged_entries: usize,
    /// Leaves valued by a rollout whose states' box meets a region of the change (all
    /// rollout-valued leaves for a model without [`Pomdp::place`]): valued again.
    pub reached_rollouts: usize,
    /// Flagged entries that the model's exact test ([`ChangeableModel::refine`]) finds changed
    /// and whose step it could not vouch unchanged ([`ChangeableModel::step_unchanged`]): each
    /// makes its sequence be revised. A sequence's flagged entries after the point it is revised
    /// from are not examined (nor counted).
    pub affected_entries: usize,
    /// Sequences simulated again from their first affected entry.
    pub revised_sequences: usize,
    /// Sequences removed because their state at the root is no longer possible.
    pub deleted_sequences: usize,
    /// Entries whose back-up was undone (the affected sequences from the root on).
    pub undone_entries: usize,
    /// Root-belief particles removed (no longer possible) or remapped.
    pub removed_particles: usize,
    pub remapped_particles: usize,
    /// Points in the spatial index after bringing it up to date.
    pub indexed_entries: usize,
    /// Model steps of the new simulations.
    pub model_steps: u64,
    pub elapsed: Duration,
}

/// Sizes of the stored policy, summed over threads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TreeStats {
    /// History entries stored (with their states), dead ones included.
    pub entries: usize,
    /// Entries revised away or deleted.
    pub dead_entries: usize,
    pub belief_nodes: usize,
    pub action_nodes: usize,
    pub observation_edges: usize,
    /// Episodes through the current root (its actions' visits).
    pub root_visits: u64,
    /// Bytes of the arenas in use (lengths, not capacities) and of the root belief.
    pub bytes: usize,
}

impl TreeStats {
    /// Bytes per stored history entry, everything included.
    pub fn bytes_per_entry(&self) -> f64 {
        self.bytes as f64 / self.entries.max(1) as f64
    }
}

/// The ABT solver: owns the model, the root belief and one tree of histories per thread.
///
/// ```
/// # use ubnav_core::solvers::{Abt, AbtConfig, Budget};
/// # fn demo<M: ubnav_core::Pomdp + Sync>(model: M, observe: impl Fn(usize) -> M::Observation)
/// # -> Result<(), ubnav_core::solvers::SolverError>
/// # where M::State: Send + Sync, M::Observation: Send + Sync {
/// let config = AbtConfig { budget: Budget::simulations(20_000), seed: 7, ..AbtConfig::default() };
/// let mut solver = Abt::new(model, config)?;
/// let plan = solver.plan()?;                  // plan.action, plan.stats
/// let observation = observe(plan.action);     // act in the world
/// solver.update(plan.action, &observation)?;  // the child becomes the root, the tree is kept
/// # Ok(()) }
/// ```
pub type Abt<M> = Solver<M, AbtSearch>;

/// ABT's search ([`Abt`] is the [`Solver`] over it).
#[derive(Debug)]
pub struct AbtSearch;

impl Search for AbtSearch {
    type Config = AbtConfig;
    type Params = Params;
    type Tree<S: Clone, O: Clone + Eq> = Tree<S, O>;

    fn resolve<M: Pomdp>(model: &M, config: &AbtConfig) -> Result<Params, SolverError> {
        let (exploration, prior, horizon) = search::resolve_common(model, &config.budget, config.threads, config.exploration, config.preferred_prior, &config.depth)?;
        Ok(Params {
            exploration,
            discount: model.discount(),
            horizon,
            rollout: config.rollout,
            use_heuristic: config.use_heuristic,
            prior,
            keep_actions: config.keep_actions_on_revision,
        })
    }

    fn exploration(params: &Params) -> f64 {
        params.exploration
    }

    fn horizon(params: &Params) -> usize {
        params.horizon
    }
}

search_config!(AbtConfig);

impl<M: Pomdp> Abt<M> {
    /// Chooses how later changes are met (revision, reset or as [`ChangeHandling::Auto`] decides).
    pub fn set_change_handling(&mut self, handling: ChangeHandling) {
        self.config.changes = handling;
    }

    /// Sizes and memory of the stored policy.
    pub fn tree_stats(&self) -> TreeStats {
        let mut s = TreeStats::default();
        for t in &self.trees {
            s.entries += t.histories.len();
            s.dead_entries += t.histories.entries.iter().filter(|e| e.has(DEAD)).count();
            s.belief_nodes += t.nodes.len();
            s.action_nodes += t.actions.len();
            s.observation_edges += t.edges.len();
            s.root_visits += u64::from(t.nodes[t.root as usize].visits);
            s.bytes += t.histories.len() * (size_of::<Entry>() + size_of::<M::State>())
                + t.nodes.len() * size_of::<BeliefNode>()
                + t.actions.len() * size_of::<ActionNode>()
                + t.edges.len() * size_of::<search::Edge<M::Observation>>()
                + t.paths.bytes();
        }
        s.bytes += self.belief.len() * size_of::<M::State>();
        s
    }

    /// Follows the real `action` and `observation`: the matching child of the root becomes the
    /// new root, keeping its whole subtree (statistics and histories included; the past above it
    /// is dropped as [`AbtConfig::drop_past`] says); the
    /// new belief is the states of the entries at that child, reinvigorated (see
    /// [`Reinvigoration`]). A child the search never produced is created (the tree is kept).
    /// When no consistent particle can be found the solver is left at its previous root and
    /// [`SolverError::BeliefDepleted`] is returned.
    pub fn update(&mut self, action: ActionId, observation: &M::Observation) -> Result<UpdateReport, SolverError> {
        self.model.check_action(action)?;
        let mut particles = Vec::new();
        let mut node_in_tree = false;
        for tree in &self.trees {
            if let Some(q) = tree.root_action(action)
                && let Some(child) = search::find_edge(&tree.edges, tree.actions[q as usize].first_edge, observation)
            {
                node_in_tree = true;
                particles.extend(tree.particles(child).into_iter().map(|e| tree.histories.states[e as usize].clone()));
            }
        }
        let mut report = UpdateReport { node_in_tree, reused: particles.len(), ..UpdateReport::default() };
        let r = self.config.reinvigoration;
        search::reinvigorate(&self.model, &self.belief, &mut particles, action, observation, &r, &mut self.rng, &mut report)?;
        report.particles = particles.len();
        for tree in &mut self.trees {
            match tree.root_action(action) {
                Some(q) => {
                    let root = tree.root;
                    let (child, _) = tree.child(root, q, observation.clone());
                    tree.set_root(child);
                    if self.config.drop_past {
                        tree.compact_if_sparse(0.5);
                    }
                }
                None => tree.reset(),
            }
        }
        self.belief = ParticleBelief::new(particles);
        Ok(report)
    }
}

impl<M> Abt<M>
where
    M: ChangeableModel + Sync,
    M::State: Send + Sync,
    M::Observation: Send + Sync,
{
    /// Applies a change of the environment to the model and, following
    /// [`AbtConfig::changes`], revises the stored histories it affects (correcting the
    /// backed-up values) or discards the tree. Root particles that the change makes impossible
    /// are removed (remapped for a change of the hidden state's distribution). When the model
    /// refuses the change, nothing changes; when no root particle survives it, the model is
    /// changed, the tree discarded, and the error is [`crate::ModelError::EmptyBelief`].
    pub fn apply_change(&mut self, change: &M::Change) -> Result<ChangeReport, SolverError> {
        let start = Instant::now();
        let impact = self.model.apply_change(change)?;
        let mut report = ChangeReport::default();
        let (kept, removed, remapped) = changed_particles(&self.model, &impact, self.belief.particles(), &mut self.rng)?;
        report.removed_particles = removed;
        report.remapped_particles = remapped;
        if kept.is_empty() {
            self.trees.iter_mut().for_each(Tree::reset);
            return Err(crate::ModelError::EmptyBelief("the change makes every particle of the root belief impossible".into()).into());
        }
        self.belief = ParticleBelief::new(kept);
        if self.config.changes == ChangeHandling::Auto {
            let (model, impact) = (&self.model, &impact);
            let samples = (AUTO_SAMPLES / self.trees.len()).max(1);
            let shares = self.trees.iter_mut().map(|t| t.affected_share(model, impact, samples));
            report.affected_share = Some(shares.sum::<f64>() / self.trees.len() as f64);
        }
        if self.config.changes == ChangeHandling::Reset || report.affected_share.is_some_and(|share| share > AUTO_REVISE_SHARE) {
            self.trees.iter_mut().for_each(Tree::reset);
            report.reset = true;
        } else {
            let (model, params, impact) = (&self.model, &self.params, &impact);
            let results = search::run_parallel(&mut self.trees, |_, tree| tree.revise(model, params, impact));
            for r in results {
                let r = r?;
                report.flagged_entries += r.flagged_entries;
                report.affected_entries += r.affected_entries;
                report.reached_rollouts += r.reached_rollouts;
                report.revised_sequences += r.revised_sequences;
                report.deleted_sequences += r.deleted_sequences;
                report.undone_entries += r.undone_entries;
                report.indexed_entries += r.indexed_entries;
                report.model_steps += r.model_steps;
            }
        }
        report.elapsed = start.elapsed();
        Ok(report)
    }
}

#[cfg(test)]
mod tests;
