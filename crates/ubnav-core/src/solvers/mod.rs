//! On-line POMDP solvers over the generic [`crate::pomdp::Pomdp`] interface.
//!
//! - [`pomcp`]: Partially Observable Monte-Carlo Planning (Silver & Veness 2010).
//! - [`abt`]: the Adaptive Belief Tree (Kurniawati & Yadav 2013), with policy re-use across
//!   steps and model changes.
//! - [`search`]: the pieces tree solvers share, one concern a module (budget, depth rule, UCB1,
//!   priors, rollouts, observation edges, statistics, root parallelisation, reinvigoration,
//!   seeding, set-up).
//! - [`solver`]: the [`Solver`] shell both are, over their own [`solver::Search`].
//! - [`registry`]: the one list of solvers users choose from by name ([`SolverKind`]), the
//!   settings they are built from and [`AnySolver`], whichever was chosen.

pub mod abt;
pub mod pomcp;
pub mod registry;
pub mod search;
pub mod solver;
#[cfg(test)]
mod test_models;

pub use solver::Solver;

use thiserror::Error;

use crate::error::ModelError;
use crate::pomdp::ActionId;

pub use abt::{Abt, AbtConfig, AbtSearch, ChangeHandling, ChangeReport};
pub use pomcp::{Pomcp, PomcpConfig, PomcpSearch, Reinvigoration, UpdateReport};
pub use registry::{AnySolver, FromSettings, SolverKind, SolverSettings};

use crate::belief::ParticleBelief;
use crate::pomdp::Pomdp;

/// What the mission runtime and the evaluations need of an on-line solver, whichever it is:
/// plan from the current root, follow the real action and observation, restart from a belief.
pub trait OnlineSolver {
    type Model: Pomdp;

    fn model(&self) -> &Self::Model;

    /// Searches from the current root within the budget and returns the best action.
    fn plan(&mut self) -> Result<Plan, SolverError>;

    /// Moves the root to the child of `(action, observation)`, rebuilding its belief as
    /// needed. `SolverError::BeliefDepleted` leaves the solver at its previous root.
    fn update(&mut self, action: ActionId, observation: &<Self::Model as Pomdp>::Observation) -> Result<UpdateReport, SolverError>;

    /// Forgets the search and restarts from `belief`.
    fn reset(&mut self, belief: ParticleBelief<<Self::Model as Pomdp>::State>) -> Result<(), SolverError>;

    /// The root's particles become `belief`, the search kept: the same belief refined by what
    /// the observations the search branches on do not carry. A solver with no search to keep
    /// restarts from it.
    fn refine_belief(&mut self, belief: ParticleBelief<<Self::Model as Pomdp>::State>) -> Result<(), SolverError> {
        self.reset(belief)
    }

    /// The particles of the current root.
    fn belief(&self) -> &ParticleBelief<<Self::Model as Pomdp>::State>;

    fn set_budget(&mut self, budget: Budget) -> Result<(), SolverError>;
}

pub use search::{ActionStats, Budget, DepthRule, Plan, PlanStats, Prior, RolloutPolicy};

/// Why a solver could not plan or follow an observation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolverError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("invalid solver configuration: {0}")]
    InvalidConfig(String),
    /// No particle consistent with the last action and observation could be found: the belief
    /// cannot be followed (the mission runtime falls back to hovering).
    #[error("belief depleted after action {action}: {reason}")]
    BeliefDepleted { action: ActionId, reason: String },
    /// The root belief's states allow no action.
    #[error("no legal action at the root")]
    NoLegalAction,
}

/// A solver that follows changes of its model's environment during a mission (obstacles
/// appearing, moving or vanishing, tags or the target prior changing): ABT revises the affected
/// histories, POMCP rebuilds its search from the surviving particles.
pub trait AdaptiveSolver<C>: OnlineSolver {
    fn apply_change(&mut self, change: &C) -> Result<(), SolverError>;
}
