//! What POMCP and ABT check and build alike when they are made: the configuration they share
//! and the root belief.

use crate::belief::ParticleBelief;
use crate::pomdp::Pomdp;
use crate::rng::Rng;
use crate::solvers::SolverError;

use super::{Budget, DepthRule, Prior, seeding::solver_rng, threads_problem};

/// Validates what POMCP and ABT configure alike (budget, threads, action count, exploration
/// constant, prior, depth rule) and returns the exploration constant in use (default
/// `r_max − r_min` of the model's reward range), the prior in the model's reward units and the
/// search horizon.
pub(crate) fn resolve_common<M: Pomdp>(
    model: &M,
    budget: &Budget,
    threads: usize,
    exploration: Option<f64>,
    prior: Option<Prior>,
    depth: &DepthRule,
) -> Result<(f64, Option<Prior>, usize), SolverError> {
    let invalid = |m: String| Err(SolverError::InvalidConfig(m));
    budget.validate()?;
    if let Some(problem) = threads_problem(threads) {
        return invalid(problem);
    }
    if model.num_actions() == 0 || model.num_actions() > u32::MAX as usize {
        return invalid(format!("cannot search over {} actions", model.num_actions()));
    }
    let (lo, hi) = model.reward_range();
    let exploration = exploration.unwrap_or(hi - lo);
    if !(exploration.is_finite() && exploration >= 0.0) {
        return invalid(format!("the exploration constant {exploration} is not a finite non-negative number"));
    }
    if let Some(prior) = prior
        && !prior.value.is_finite()
    {
        return invalid(format!("the prior value {} is not finite", prior.value));
    }
    Ok((exploration, prior.map(|p| p.in_reward_units(model)), depth.horizon(model.discount())?))
}

/// `particles` samples of the model's initial belief, drawn from the solver's own stream, and
/// that stream.
pub(crate) fn initial_belief<M: Pomdp>(model: &M, particles: usize, seed: u64) -> Result<(ParticleBelief<M::State>, Rng), SolverError> {
    if let Some(problem) = crate::belief::particle_count_problem(particles) {
        return Err(SolverError::InvalidConfig(format!("initial_particles {problem}")));
    }
    let mut rng = solver_rng(seed);
    let belief = ParticleBelief::initial(model, particles, &mut rng)?;
    Ok((belief, rng))
}

/// Refuses a belief without particles: `what` names it in the error.
pub(crate) fn require_particles<S: Clone>(belief: &ParticleBelief<S>, what: &str) -> Result<(), SolverError> {
    if belief.is_empty() {
        return Err(SolverError::InvalidConfig(format!("{what} has no particles")));
    }
    Ok(())
}
