//! The generative POMDP interface every solver works against.
//!
//! A model is a black-box simulator in the sense of Silver & Veness (2010): it samples start
//! states from the initial belief and, given a state and an action, samples the next state, the
//! observation, the reward and whether the episode ended. Actions are indices `0..num_actions()`
//! so that search trees can store them compactly. Every random draw comes from the `Rng` passed
//! in, so the same seed gives the same trajectory.

use std::hash::Hash;

use crate::error::ModelError;
use crate::rng::Rng;

/// Index of an action in `0..Pomdp::num_actions()`.
pub type ActionId = usize;

/// The outcome of one generative step.
#[derive(Debug, Clone, PartialEq)]
pub struct Step<S, O> {
    pub state: S,
    pub observation: O,
    pub reward: f64,
    pub terminal: bool,
}

/// The most coordinates [`Pomdp::place`] writes.
pub const MAX_PLACE_DIMS: usize = 8;

/// A generative POMDP `(S, A, O, T, Z, R, γ)`.
///
/// Only the sampling functions are required; the hooks have defaults that say "no extra
/// knowledge". Every function returns a `Result` because models written outside Rust (Python)
/// can fail; the core's own models never do.
pub trait Pomdp {
    /// Cheap to copy: solvers hold thousands of particles.
    type State: Clone;
    /// Hashable and comparable: search trees branch on observations.
    type Observation: Clone + Eq + Hash;

    fn num_actions(&self) -> usize;

    /// A human-readable action name for reports.
    fn action_name(&self, action: ActionId) -> String {
        format!("a{action}")
    }

    /// The discount factor γ in (0, 1].
    fn discount(&self) -> f64;

    /// The smallest and largest immediate reward (for exploration constants and value bounds).
    fn reward_range(&self) -> (f64, f64);

    /// A state drawn from the initial belief b₀.
    fn sample_initial_state(&self, rng: &mut Rng) -> Result<Self::State, ModelError>;

    /// `(s', o, r, terminal) ~ G(s, a)`.
    fn step(
        &self,
        state: &Self::State,
        action: ActionId,
        rng: &mut Rng,
    ) -> Result<Step<Self::State, Self::Observation>, ModelError>;

    /// The actions allowed in `state`, written into `out` (cleared first). Default: all.
    fn legal_actions(&self, _state: &Self::State, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        out.clear();
        out.extend(0..self.num_actions());
        Ok(())
    }

    /// Whether [`Pomdp::legal_actions`] lists every action in every state, so that
    /// [`Pomdp::sample_legal_action`] draws from `0..num_actions()` without asking for the list.
    /// Default: `false`, which is always correct; a model that keeps the default
    /// `legal_actions` may say `true`.
    fn every_action_legal(&self) -> bool {
        false
    }

    /// A uniformly random legal action in `state`, `None` when there is none: what uniform random
    /// rollouts draw at every step. The default lists [`Pomdp::legal_actions`] into `scratch` and
    /// picks one. A model that can test legality cheaply should override it, e.g. by rejection
    /// from `0..num_actions()`, which spares materialising the list at every rollout step (the
    /// dominant cost of a rollout on small models).
    #[inline(always)]
    fn sample_legal_action(
        &self,
        state: &Self::State,
        rng: &mut Rng,
        scratch: &mut Vec<ActionId>,
    ) -> Result<Option<ActionId>, ModelError> {
        // The same draw either way: the list would be `0..num_actions()`.
        if self.every_action_legal() {
            return Ok(Some(crate::rng::uniform_index(rng, self.num_actions())));
        }
        self.legal_actions(state, scratch)?;
        Ok((!scratch.is_empty()).then(|| scratch[crate::rng::uniform_index(rng, scratch.len())]))
    }

    /// The actions a search tree gives a node whose state is `state`, written into `out`
    /// (cleared first). Default: the legal ones. A model may leave out actions no policy worth
    /// having takes there: the tree spends no simulations on them, while rollouts still draw
    /// from the legal (or the preferred) actions, so it costs nothing per rollout step.
    fn tree_actions(&self, state: &Self::State, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        self.legal_actions(state, out)
    }

    /// Domain knowledge for rollouts and tree priors: the actions worth trying first in
    /// `state`, written into `out` (cleared first). Empty means no preference.
    fn preferred_actions(&self, _state: &Self::State, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        out.clear();
        Ok(())
    }

    /// An estimate of the optimal value from `state` (for example the value of the fully
    /// observed MDP), used by solvers at new leaves instead of a random rollout. `None`: no
    /// estimate, roll out.
    fn heuristic_value(&self, _state: &Self::State) -> Result<Option<f64>, ModelError> {
        Ok(None)
    }

    /// Where `state` is: its coordinates written into `out` (at most `out.len()`, which is
    /// [`MAX_PLACE_DIMS`]); returns how many, 0 (the default) when states have no place. A
    /// solver that keeps its simulations across model changes (ABT) records the box the states
    /// of each rollout span, so that a change re-values the rollouts it reaches: a
    /// [`crate::changes::ChangeableModel`] writes its spatial key here, dimension
    /// by dimension (without it every rollout counts as reached by every change).
    fn place(&self, _state: &Self::State, _out: &mut [f64]) -> usize {
        0
    }

    /// Particle reinvigoration: a state near `state` that is still consistent with the last
    /// `action` and `observation` (a "local transform" in Silver & Veness 2010). `None` when the
    /// model has no such move, or the move produced an inconsistent state.
    fn local_transform(
        &self,
        _state: &Self::State,
        _action: ActionId,
        _observation: &Self::Observation,
        _rng: &mut Rng,
    ) -> Result<Option<Self::State>, ModelError> {
        Ok(None)
    }

    /// The observation likelihood `p(o | s', a)`, for weighted particle filters and solvers that
    /// need it. `None` when the model does not provide one.
    fn observation_probability(
        &self,
        _next_state: &Self::State,
        _action: ActionId,
        _observation: &Self::Observation,
    ) -> Result<Option<f64>, ModelError> {
        Ok(None)
    }

    /// Checks an action index coming from outside the solver.
    fn check_action(&self, action: ActionId) -> Result<(), ModelError> {
        let num_actions = self.num_actions();
        if action < num_actions { Ok(()) } else { Err(ModelError::InvalidAction { action, num_actions }) }
    }
}

/// Shared and borrowed models are models too, so solvers can own an `Arc` of a model that the
/// mission runtime also uses, or borrow one for a single evaluation.
macro_rules! forward_pomdp {
    ($($wrapper:ty),*) => {$(
        impl<M: Pomdp + ?Sized> Pomdp for $wrapper {
            type State = M::State;
            type Observation = M::Observation;
            #[inline(always)]
            fn num_actions(&self) -> usize { (**self).num_actions() }
            #[inline(always)]
            fn action_name(&self, action: ActionId) -> String { (**self).action_name(action) }
            #[inline(always)]
            fn discount(&self) -> f64 { (**self).discount() }
            #[inline(always)]
            fn reward_range(&self) -> (f64, f64) { (**self).reward_range() }
            #[inline(always)]
            fn sample_initial_state(&self, rng: &mut Rng) -> Result<Self::State, ModelError> { (**self).sample_initial_state(rng) }
            #[inline(always)]
            fn step(&self, state: &Self::State, action: ActionId, rng: &mut Rng) -> Result<Step<Self::State, Self::Observation>, ModelError> {
                (**self).step(state, action, rng)
            }
            #[inline(always)]
            fn legal_actions(&self, state: &Self::State, out: &mut Vec<ActionId>) -> Result<(), ModelError> { (**self).legal_actions(state, out) }
            #[inline(always)]
            fn every_action_legal(&self) -> bool { (**self).every_action_legal() }
            #[inline(always)]
            fn sample_legal_action(&self, state: &Self::State, rng: &mut Rng, scratch: &mut Vec<ActionId>) -> Result<Option<ActionId>, ModelError> {
                (**self).sample_legal_action(state, rng, scratch)
            }
            #[inline(always)]
            fn tree_actions(&self, state: &Self::State, out: &mut Vec<ActionId>) -> Result<(), ModelError> { (**self).tree_actions(state, out) }
            #[inline(always)]
            fn preferred_actions(&self, state: &Self::State, out: &mut Vec<ActionId>) -> Result<(), ModelError> { (**self).preferred_actions(state, out) }
            #[inline(always)]
            fn heuristic_value(&self, state: &Self::State) -> Result<Option<f64>, ModelError> { (**self).heuristic_value(state) }
            #[inline(always)]
            fn place(&self, state: &Self::State, out: &mut [f64]) -> usize { (**self).place(state, out) }
            #[inline(always)]
            fn local_transform(&self, state: &Self::State, action: ActionId, observation: &Self::Observation, rng: &mut Rng) -> Result<Option<Self::State>, ModelError> {
                (**self).local_transform(state, action, observation, rng)
            }
            #[inline(always)]
            fn observation_probability(&self, next: &Self::State, action: ActionId, observation: &Self::Observation) -> Result<Option<f64>, ModelError> {
                (**self).observation_probability(next, action, observation)
            }
        }
    )*};
}

forward_pomdp!(&M, std::sync::Arc<M>);
