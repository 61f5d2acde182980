//! Particle beliefs and their Bayesian update, kept apart from the solvers (a belief updater is
//! its own component, as in POMDPs.jl): the mission runtime uses it to follow the real
//! observations, and solvers use it to rebuild a root that the search never reached.

use crate::error::ModelError;
use crate::pomdp::{ActionId, Pomdp, Step};
use crate::rng::{self, Rng};

/// The most particles a belief may start with. A million UAV states are a few hundred megabytes
/// once the search trees hold their share; an allocation much beyond that aborts the process
/// (exit 134) instead of failing, so counts from the user are bounded here.
pub const MAX_PARTICLES: usize = 1_000_000;

/// What is wrong with a belief of `n` particles (`must be …`), if anything; the caller names
/// the field.
pub fn particle_count_problem(n: usize) -> Option<String> {
    match n {
        0 => Some("must be at least 1".into()),
        n if n > MAX_PARTICLES => Some(format!("must be at most {MAX_PARTICLES}, got {n}")),
        _ => None,
    }
}

/// An unweighted set of state samples.
#[derive(Debug, Clone, PartialEq)]
pub struct ParticleBelief<S> {
    particles: Vec<S>,
}

/// How a belief update went: how many candidate successors were simulated for how many kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UpdateStats {
    pub attempts: usize,
    pub accepted: usize,
}

impl<S: Clone> ParticleBelief<S> {
    pub fn new(particles: Vec<S>) -> Self {
        Self { particles }
    }

    /// `n` samples of the model's initial belief b₀.
    pub fn initial<M: Pomdp<State = S>>(model: &M, n: usize, rng: &mut Rng) -> Result<Self, ModelError> {
        let particles = (0..n).map(|_| model.sample_initial_state(rng)).collect::<Result<_, _>>()?;
        Ok(Self { particles })
    }

    pub fn particles(&self) -> &[S] {
        &self.particles
    }

    pub fn into_particles(self) -> Vec<S> {
        self.particles
    }

    pub fn len(&self) -> usize {
        self.particles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// A particle drawn uniformly, or `None` for an empty belief.
    pub fn sample(&self, rng: &mut Rng) -> Option<&S> {
        (!self.particles.is_empty()).then(|| &self.particles[rng::index(rng, self.particles.len())])
    }

    /// The exact rejection-sampling update `b' ∝ Σ_s T(s'|s,a) Z(o|s',a) b(s)`: simulate `a` from
    /// particles drawn from `self` and keep the successors whose sampled observation equals `o`,
    /// until `target` are kept or `max_attempts` simulations were spent. Works with any
    /// generative model; an empty result is an error, never a silent empty belief.
    ///
    /// The update follows a real step that did not end the episode, so a successor whose step
    /// was terminal (a collision, say) is no possible state: it is dropped, as the search trees
    /// drop it.
    pub fn update_by_rejection<M: Pomdp<State = S>>(
        &self,
        model: &M,
        action: ActionId,
        observation: &M::Observation,
        target: usize,
        max_attempts: usize,
        rng: &mut Rng,
    ) -> Result<(Self, UpdateStats), ModelError> {
        model.check_action(action)?;
        self.filter_by_rejection(|s, rng| model.step(s, action, rng).map(Some), observation, target, max_attempts, rng)
    }

    /// [`Self::update_by_rejection`] with the successors of `successor`, which simulates the
    /// action from a particle or rejects the particle first (`None`): a real observation the
    /// model's own steps do not produce, such as a fix whose detector measured its accuracy.
    pub fn filter_by_rejection<O: PartialEq>(
        &self,
        mut successor: impl FnMut(&S, &mut Rng) -> Result<Option<Step<S, O>>, ModelError>,
        observation: &O,
        target: usize,
        max_attempts: usize,
        rng: &mut Rng,
    ) -> Result<(Self, UpdateStats), ModelError> {
        let mut kept = Vec::with_capacity(target);
        let mut attempts = 0;
        while kept.len() < target && attempts < max_attempts {
            let Some(state) = self.sample(rng) else { break };
            attempts += 1;
            if let Some(step) = successor(state, rng)?
                && !step.terminal
                && step.observation == *observation
            {
                kept.push(step.state);
            }
        }
        let stats = UpdateStats { attempts, accepted: kept.len() };
        if kept.is_empty() {
            return Err(ModelError::EmptyBelief(format!(
                "no successor of {} particles matched the observation without ending the episode in {attempts} simulations",
                self.len()
            )));
        }
        Ok((Self { particles: kept }, stats))
    }

    /// The sequential-importance-resampling update with the model's likelihood `p(o | s', a)`:
    /// every particle is propagated once, weighted, and `target` particles are drawn by
    /// systematic resampling. Needs `Pomdp::observation_probability`. A successor whose step was
    /// terminal has weight 0 (see [`ParticleBelief::update_by_rejection`]).
    pub fn update_by_importance<M: Pomdp<State = S>>(
        &self,
        model: &M,
        action: ActionId,
        observation: &M::Observation,
        target: usize,
        rng: &mut Rng,
    ) -> Result<(Self, UpdateStats), ModelError> {
        model.check_action(action)?;
        let mut successors = Vec::with_capacity(self.len());
        let mut weights = Vec::with_capacity(self.len());
        for state in &self.particles {
            let step = model.step(state, action, rng)?;
            let w = model
                .observation_probability(&step.state, action, observation)?
                .ok_or(ModelError::NoObservationLikelihood)?;
            successors.push(step.state);
            let w = if step.terminal { 0.0 } else { w };
            weights.push(w);
        }
        let accepted = weights.iter().filter(|w| **w > 0.0).count();
        let stats = UpdateStats { attempts: self.len(), accepted };
        if accepted == 0 {
            return Err(ModelError::EmptyBelief(format!(
                "all {} propagated particles have zero likelihood for the observation or ended the episode",
                self.len()
            )));
        }
        let particles = systematic_resample(&successors, &weights, target, rng);
        Ok((Self { particles }, stats))
    }
}

/// Systematic resampling: `n` draws with one uniform offset, low variance, O(len + n).
fn systematic_resample<S: Clone>(items: &[S], weights: &[f64], n: usize, rng: &mut Rng) -> Vec<S> {
    let total: f64 = weights.iter().sum();
    let step = total / n as f64;
    let mut position = rng::uniform(rng) * step;
    let mut cumulative = 0.0;
    let mut out = Vec::with_capacity(n);
    let mut i = 0;
    for (item, &w) in items.iter().zip(weights) {
        cumulative += w;
        while i < n && position < cumulative {
            out.push(item.clone());
            position += step;
            i += 1;
        }
    }
    // Rounding can leave the last draw short of the total: it belongs to the last positive weight.
    if let Some(last) = weights.iter().rposition(|w| *w > 0.0) {
        out.resize(n, items[last].clone());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::models::tiger::{Door, LISTEN, Tiger, TigerObservation};

    fn fraction_left(b: &ParticleBelief<Door>) -> f64 {
        b.particles().iter().filter(|s| **s == Door::Left).count() as f64 / b.len() as f64
    }

    fn tiger() -> Tiger {
        Tiger::default()
    }

    #[test]
    fn rejection_update_follows_bayes_rule() {
        let mut rng = rng::seeded(3);
        let b0 = ParticleBelief::initial(&tiger(), 20_000, &mut rng).unwrap();
        let (b1, stats) = b0.update_by_rejection(&tiger(), LISTEN, &TigerObservation::HeardLeft, 20_000, 1_000_000, &mut rng).unwrap();
        assert_eq!(stats.accepted, 20_000);
        // P(left | heard left) = 0.85·0.5 / (0.85·0.5 + 0.15·0.5) = 0.85; acceptance rate 1/2.
        assert!((fraction_left(&b1) - 0.85).abs() < 0.01);
        assert!((stats.attempts as f64 / 40_000.0 - 1.0).abs() < 0.03);
        let (b2, _) = b1.update_by_rejection(&tiger(), LISTEN, &TigerObservation::HeardLeft, 20_000, 1_000_000, &mut rng).unwrap();
        // Two consistent hearings: 0.85² / (0.85² + 0.15²) = 0.9698.
        assert!((fraction_left(&b2) - 0.9698).abs() < 0.01);
    }

    #[test]
    fn importance_update_follows_bayes_rule() {
        let mut rng = rng::seeded(4);
        let b0 = ParticleBelief::initial(&tiger(), 50_000, &mut rng).unwrap();
        let (b1, _) = b0.update_by_importance(&tiger(), LISTEN, &TigerObservation::HeardRight, 50_000, &mut rng).unwrap();
        assert_eq!(b1.len(), 50_000);
        assert!((fraction_left(&b1) - 0.15).abs() < 0.01);
    }

    #[test]
    fn impossible_observation_is_an_error_not_an_empty_belief() {
        let mut rng = rng::seeded(5);
        let only_right = ParticleBelief::new(vec![Door::Right; 10]);
        // With zero attempts allowed nothing can match.
        let err = only_right.update_by_rejection(&tiger(), LISTEN, &TigerObservation::HeardLeft, 10, 0, &mut rng).unwrap_err();
        assert!(matches!(err, ModelError::EmptyBelief(_)));
        let err = ParticleBelief::<Door>::new(vec![]).update_by_rejection(&tiger(), LISTEN, &TigerObservation::HeardLeft, 10, 100, &mut rng);
        assert!(matches!(err, Err(ModelError::EmptyBelief(_))));
    }

    #[test]
    fn invalid_action_is_rejected() {
        let mut rng = rng::seeded(6);
        let b = ParticleBelief::new(vec![Door::Left]);
        let err = b.update_by_rejection(&tiger(), 7, &TigerObservation::HeardLeft, 1, 10, &mut rng).unwrap_err();
        assert_eq!(err, ModelError::InvalidAction { action: 7, num_actions: 3 });
    }

    /// State 0 or 1, both observed as `()`: from 0 every action ends the episode (a collision),
    /// from 1 it goes on. Only state 1 can follow a step that did not end the episode.
    struct Cliff;

    impl Pomdp for Cliff {
        type State = u8;
        type Observation = ();
        fn num_actions(&self) -> usize {
            1
        }
        fn discount(&self) -> f64 {
            0.9
        }
        fn reward_range(&self) -> (f64, f64) {
            (-1.0, 0.0)
        }
        fn sample_initial_state(&self, rng: &mut Rng) -> Result<u8, ModelError> {
            Ok(u8::from(rng::uniform(rng) < 0.5))
        }
        fn step(&self, s: &u8, _a: ActionId, _rng: &mut Rng) -> Result<crate::pomdp::Step<u8, ()>, ModelError> {
            Ok(crate::pomdp::Step { state: *s, observation: (), reward: -f64::from(1 - *s), terminal: *s == 0 })
        }
        fn observation_probability(&self, _s: &u8, _a: ActionId, _o: &()) -> Result<Option<f64>, ModelError> {
            Ok(Some(1.0))
        }
    }

    #[test]
    fn updates_drop_successors_that_ended_the_episode() {
        let mut rng = rng::seeded(9);
        let b0 = ParticleBelief::initial(&Cliff, 2000, &mut rng).unwrap();
        let (b1, stats) = b0.update_by_rejection(&Cliff, 0, &(), 1000, 100_000, &mut rng).unwrap();
        assert!(b1.particles().iter().all(|s| *s == 1), "a successor that ended the episode survived");
        // Half the candidates end the episode: about 2000 attempts for 1000 kept.
        assert_eq!(stats.accepted, 1000);
        assert!((stats.attempts as f64 / 2000.0 - 1.0).abs() < 0.1, "{stats:?}");
        let (b1, stats) = b0.update_by_importance(&Cliff, 0, &(), 1000, &mut rng).unwrap();
        assert!(b1.particles().iter().all(|s| *s == 1), "a successor that ended the episode survived");
        assert_eq!(stats.accepted, b0.particles().iter().filter(|s| **s == 1).count());
        // Only terminal successors: nothing can follow.
        let doomed = ParticleBelief::new(vec![0u8; 10]);
        assert!(matches!(doomed.update_by_rejection(&Cliff, 0, &(), 10, 100, &mut rng), Err(ModelError::EmptyBelief(_))));
        assert!(matches!(doomed.update_by_importance(&Cliff, 0, &(), 10, &mut rng), Err(ModelError::EmptyBelief(_))));
    }

    #[test]
    fn systematic_resampling_preserves_proportions() {
        let mut rng = rng::seeded(8);
        let out = systematic_resample(&['a', 'b', 'c'], &[1.0, 0.0, 3.0], 1000, &mut rng);
        assert_eq!(out.len(), 1000);
        assert_eq!(out.iter().filter(|c| **c == 'b').count(), 0);
        assert_eq!(out.iter().filter(|c| **c == 'a').count(), 250);
    }
}
