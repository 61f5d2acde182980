//! On-line POMDP solvers over the generic [`crate::pomdp::Pomdp`] interface.
//!
//! - [`pomcp`]: Partially Observable Monte-Carlo Planning (Silver & Veness 2010).
//! - [`search`]: the pieces tree solvers share (UCB1, rollouts, depth rule, budget, statistics).

pub mod pomcp;
pub mod search;

use thiserror::Error;

use crate::error::ModelError;
use crate::pomdp::ActionId;

pub use pomcp::{Pomcp, PomcpConfig, Reinvigoration, UpdateReport};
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
