//! Rebuilding the root belief after an update: the particles the tree produced, topped up by
//! local transforms, rejection sampling and, last, importance resampling.

use crate::belief::ParticleBelief;
use crate::error::ModelError;
use crate::pomdp::{ActionId, Pomdp};
use crate::rng::{self, Rng};
use crate::solvers::SolverError;

/// How the belief is topped up after every update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reinvigoration {
    /// The new root belief is filled up to at least this many particles.
    pub min_particles: usize,
    /// Particles added after every update even when the tree gave `min_particles` or more.
    pub extra_particles: usize,
    /// Rejection sampling spends at most this many model steps per wanted particle.
    pub max_attempts_per_particle: usize,
}

impl Default for Reinvigoration {
    fn default() -> Self {
        Self { min_particles: 1000, extra_particles: 0, max_attempts_per_particle: 100 }
    }
}

/// How a solver rebuilt its belief after an update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, schemars::JsonSchema)]
pub struct UpdateReport {
    /// Whether a search tree had already produced the (action, observation) child.
    pub node_in_tree: bool,
    /// Particles that reached that child during the search.
    pub reused: usize,
    /// Particles added by the model's local transforms.
    pub transformed: usize,
    /// Particles added by rejection sampling from the previous belief.
    pub rejection: usize,
    /// Particles drawn by importance resampling from the previous belief.
    pub importance: usize,
    /// The new belief's size.
    pub particles: usize,
}

/// Tops up `particles`, the states the search tree(s) produced for the new root after `action`
/// and `observation`, following `r`: local transforms of those particles first, then rejection
/// sampling from `previous` (the old root belief), then, only if still empty, importance
/// resampling with the model's likelihood. Counts go into `report`. An empty result is
/// [`SolverError::BeliefDepleted`].
#[allow(clippy::too_many_arguments)]
pub fn reinvigorate<M: Pomdp>(
    model: &M,
    previous: &ParticleBelief<M::State>,
    particles: &mut Vec<M::State>,
    action: ActionId,
    observation: &M::Observation,
    r: &Reinvigoration,
    rng: &mut Rng,
    report: &mut UpdateReport,
) -> Result<(), SolverError> {
    let target = r.min_particles.max(particles.len() + r.extra_particles).max(1);
    let wanted = target.saturating_sub(particles.len());
    // Local transforms of particles already consistent with (action, observation); give up
    // early on a model that offers none.
    if wanted > 0 && !particles.is_empty() {
        let mut tries = 0;
        while report.transformed < wanted && tries < 4 * wanted && !(tries >= 16 && report.transformed == 0) {
            tries += 1;
            let i = rng::index(rng, particles.len());
            if let Some(s) = model.local_transform(&particles[i], action, observation, rng)? {
                particles.push(s);
                report.transformed += 1;
            }
        }
    }
    let wanted = target.saturating_sub(particles.len());
    if wanted > 0 && r.max_attempts_per_particle > 0 {
        let attempts = wanted.saturating_mul(r.max_attempts_per_particle);
        match previous.update_by_rejection(model, action, observation, wanted, attempts, rng) {
            Ok((b, _)) => {
                report.rejection = b.len();
                particles.extend(b.into_particles());
            }
            Err(ModelError::EmptyBelief(_)) => {}
            Err(e) => return Err(e.into()),
        }
    }
    if particles.is_empty() {
        match previous.update_by_importance(model, action, observation, target, rng) {
            Ok((b, _)) => {
                report.importance = b.len();
                particles.extend(b.into_particles());
            }
            Err(ModelError::EmptyBelief(_) | ModelError::NoObservationLikelihood) => {}
            Err(e) => return Err(e.into()),
        }
    }
    if particles.is_empty() {
        return Err(SolverError::BeliefDepleted {
            action,
            reason: format!(
                "no successor of the {} particles matched the observation (rejection: at most {} \
                 attempts per particle; importance: no likelihood or all zero)",
                previous.len(),
                r.max_attempts_per_particle
            ),
        });
    }
    Ok(())
}
