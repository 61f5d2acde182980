//! The value of a new leaf by a rollout: the rollout policy and the loop that plays it.

use crate::error::ModelError;
use crate::pomdp::{ActionId, Pomdp};
use crate::rng::{Rng, uniform_index};

/// The policy that estimates the value of a new leaf.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RolloutPolicy {
    /// Uniformly random legal actions.
    #[default]
    Uniform,
    /// Uniformly random among the model's preferred actions, or among the legal actions when
    /// the model prefers none.
    Preferred,
}

impl RolloutPolicy {
    /// The action the policy plays in `state` (`None`: the state has no legal action). Under
    /// [`RolloutPolicy::Preferred`], `scratch.preferred` holds the model's preferred actions
    /// afterwards, empty where it drew from the legal ones.
    #[inline]
    pub fn choose<M: Pomdp>(self, model: &M, state: &M::State, rng: &mut Rng, scratch: &mut Scratch) -> Result<Option<ActionId>, ModelError> {
        match self {
            RolloutPolicy::Uniform => model.sample_legal_action(state, rng, &mut scratch.legal),
            RolloutPolicy::Preferred => {
                model.preferred_actions(state, &mut scratch.preferred)?;
                if scratch.preferred.is_empty() {
                    model.sample_legal_action(state, rng, &mut scratch.legal)
                } else {
                    Ok(Some(scratch.preferred[uniform_index(rng, scratch.preferred.len())]))
                }
            }
        }
    }
}

/// Reusable buffers so that the hot loop never allocates.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    pub legal: Vec<ActionId>,
    pub preferred: Vec<ActionId>,
}

impl Scratch {
    pub fn new(num_actions: usize) -> Self {
        Self { legal: Vec::with_capacity(num_actions), preferred: Vec::with_capacity(num_actions) }
    }
}

/// The outcome of a rollout: its discounted return (from the rollout's first state) and the
/// number of model steps it took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutOutcome {
    pub value: f64,
    pub steps: usize,
}

/// Rolls out `policy` from `state`, which is `depth` steps below the root, until a terminal
/// step, the horizon, or a state with no legal action.
#[inline]
pub fn rollout<M: Pomdp>(
    model: &M,
    policy: RolloutPolicy,
    state: M::State,
    depth: usize,
    horizon: usize,
    rng: &mut Rng,
    scratch: &mut Scratch,
) -> Result<RolloutOutcome, ModelError> {
    rollout_visiting(model, policy, state, depth, horizon, rng, scratch, |_| {})
}

/// [`rollout`], showing `visit` every state of it: the first and each one a step reaches.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn rollout_visiting<M: Pomdp>(
    model: &M,
    policy: RolloutPolicy,
    mut state: M::State,
    mut depth: usize,
    horizon: usize,
    rng: &mut Rng,
    scratch: &mut Scratch,
    mut visit: impl FnMut(&M::State),
) -> Result<RolloutOutcome, ModelError> {
    visit(&state);
    let gamma = model.discount();
    let mut value = 0.0;
    let mut weight = 1.0;
    let mut steps = 0;
    while depth < horizon {
        let Some(action) = policy.choose(model, &state, rng, scratch)? else { break };
        let step = model.step(&state, action, rng)?;
        steps += 1;
        value += weight * step.reward;
        visit(&step.state);
        if step.terminal {
            break;
        }
        weight *= gamma;
        state = step.state;
        depth += 1;
    }
    Ok(RolloutOutcome { value, steps })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    /// Action a gives reward a; actions 0..3 are legal, only action 2 preferred (when `prefer`).
    struct Steps {
        prefer: bool,
    }

    impl Pomdp for Steps {
        type State = u8;
        type Observation = u8;
        fn num_actions(&self) -> usize {
            4
        }
        fn discount(&self) -> f64 {
            0.5
        }
        fn reward_range(&self) -> (f64, f64) {
            (0.0, 3.0)
        }
        fn sample_initial_state(&self, _rng: &mut Rng) -> Result<u8, ModelError> {
            Ok(0)
        }
        fn step(&self, s: &u8, a: ActionId, _rng: &mut Rng) -> Result<crate::pomdp::Step<u8, u8>, ModelError> {
            Ok(crate::pomdp::Step { state: s + 1, observation: 0, reward: a as f64, terminal: *s == 9 })
        }
        fn legal_actions(&self, _s: &u8, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
            out.clear();
            out.extend(0..3);
            Ok(())
        }
        fn preferred_actions(&self, _s: &u8, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
            out.clear();
            if self.prefer {
                out.push(2);
            }
            Ok(())
        }
    }

    #[test]
    fn rollouts_follow_the_policy_depth_and_terminal_steps() {
        let mut rng = rng::seeded(1);
        let mut scratch = Scratch::new(4);
        let model = Steps { prefer: true };
        // Preferred: always action 2; from depth 1 to horizon 4: 2 + 2·0.5 + 2·0.25 = 3.5.
        let out = rollout(&model, RolloutPolicy::Preferred, 0, 1, 4, &mut rng, &mut scratch).unwrap();
        assert_eq!(out, RolloutOutcome { value: 3.5, steps: 3 });
        // The step from state 9 is terminal: it counts, nothing after it.
        let out = rollout(&model, RolloutPolicy::Preferred, 8, 0, 100, &mut rng, &mut scratch).unwrap();
        assert_eq!(out, RolloutOutcome { value: 2.0 + 2.0 * 0.5, steps: 2 });
        // No preference: uniform over the legal actions 0..3 (never the illegal 3).
        let model = Steps { prefer: false };
        let mut counts = [0; 4];
        for _ in 0..3000 {
            let out = rollout(&model, RolloutPolicy::Preferred, 0, 0, 1, &mut rng, &mut scratch).unwrap();
            counts[out.value as usize] += 1;
        }
        assert_eq!(counts[3], 0);
        assert!(counts[..3].iter().all(|&c| c > 900), "{counts:?}");
        let out = rollout(&model, RolloutPolicy::Uniform, 0, 5, 5, &mut rng, &mut scratch).unwrap();
        assert_eq!(out, RolloutOutcome { value: 0.0, steps: 0 });
    }

    #[test]
    fn a_visited_rollout_shows_every_state_it_reaches() {
        let (mut rng, mut scratch) = (rng::seeded(1), Scratch::new(4));
        let model = Steps { prefer: true };
        let mut seen = Vec::new();
        // From 6 at depth 0: steps to 7, 8, 9 and the terminal step from 9 to 10.
        let out = rollout_visiting(&model, RolloutPolicy::Preferred, 6, 0, 100, &mut rng, &mut scratch, |s| seen.push(*s)).unwrap();
        assert_eq!((out.steps, seen), (4, vec![6, 7, 8, 9, 10]));
        // At the horizon already: the first state only.
        let mut seen = Vec::new();
        rollout_visiting(&model, RolloutPolicy::Preferred, 6, 3, 3, &mut rng, &mut scratch, |s| seen.push(*s)).unwrap();
        assert_eq!(seen, vec![6]);
    }
}
