//! Pieces every Monte-Carlo tree solver shares (POMCP and ABT): the UCB1 rule, the rollout
//! policy, the search-depth rule, the planning budget and its cheap deadline check, observation
//! edges of arena trees, the statistics a plan reports and their merging over root-parallel
//! threads, belief reinvigoration after an update, and per-thread seed derivation.
//!
//! One concern a file: [`budget`] (the budget and its clock), [`depth`] (the search depth),
//! [`ucb`] (selection in the tree), [`prior`] (preferred actions' virtual statistics),
//! [`rollout`] (leaf values by rollouts), [`edges`] (observation edges of arena trees),
//! [`stats`] (what a plan reports), [`parallel`] (root parallelisation), [`reinvigoration`]
//! (the belief after an update), [`seeding`] (random streams) and [`setup`] (what both solvers
//! check and build when made).

pub mod budget;
pub mod depth;
pub mod edges;
pub mod parallel;
pub mod prior;
pub mod reinvigoration;
pub mod rollout;
pub mod seeding;
pub mod setup;
pub mod stats;
pub mod ucb;

pub use budget::{Budget, BudgetClock};
pub use depth::DepthRule;
pub use edges::{Edge, NO_INDEX, find_edge, find_edge_to_front};
pub use parallel::{MAX_THREADS, run_parallel, threads_problem};
pub use prior::Prior;
pub use reinvigoration::{Reinvigoration, UpdateReport, reinvigorate};
pub use rollout::{RolloutOutcome, RolloutPolicy, Scratch, rollout, rollout_visiting};
pub use seeding::derive_seed;
pub(crate) use seeding::{solver_rng, thread_rngs};
pub(crate) use setup::{initial_belief, require_particles, resolve_common};
pub(crate) use stats::summarise;
pub use stats::{ActionStats, Counters, Plan, PlanStats, best_action, merge_root_actions};
pub use ucb::{select_ucb1, ucb1};
