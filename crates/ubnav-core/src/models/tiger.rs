//! The Tiger problem (Kaelbling, Littman & Cassandra 1998, "Planning and acting in partially
//! observable stochastic domains", Section 4.1), in its classic infinite-horizon form.
//!
//! A tiger is behind one of two doors. The agent may listen (a small cost, and it hears the
//! tiger behind the correct door with probability 0.85) or open a door (a treasure behind the
//! other door, the tiger behind the one with the tiger). Opening a door resets the problem: the
//! tiger is placed behind a door uniformly at random again and the episode goes on; it is never
//! terminal.
//!
//! Observation after opening a door: in Cassandra's `tiger.95.POMDP` the agent then hears left or
//! right with probability ½ each, which carries no information. Here it observes
//! [`TigerObservation::Nothing`] instead: the same information (none), the same optimal values
//! and policies, but a search tree does not branch twice on a meaningless observation.

use crate::error::{ModelError, ScenarioError};
use crate::pomdp::{ActionId, Pomdp, Step};
use crate::rng::{self, Rng};

/// Listen for the tiger.
pub const LISTEN: ActionId = 0;
/// Open the left door.
pub const OPEN_LEFT: ActionId = 1;
/// Open the right door.
pub const OPEN_RIGHT: ActionId = 2;

/// A door; the state is the door the tiger is behind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Door {
    Left,
    Right,
}

impl Door {
    fn other(self) -> Self {
        match self {
            Door::Left => Door::Right,
            Door::Right => Door::Left,
        }
    }
}

/// What the agent perceives after an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TigerObservation {
    /// After listening: the tiger seemed to be behind the left door.
    HeardLeft,
    /// After listening: the tiger seemed to be behind the right door.
    HeardRight,
    /// After opening a door (the problem was reset).
    Nothing,
}

impl TigerObservation {
    fn heard(door: Door) -> Self {
        match door {
            Door::Left => TigerObservation::HeardLeft,
            Door::Right => TigerObservation::HeardRight,
        }
    }
}

/// The parameters of Tiger. [`Default`] gives the classic constants of Kaelbling et al. (1998)
/// and Cassandra's `tiger.95.POMDP`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TigerConfig {
    /// Probability that listening reports the tiger's true door (classic 0.85).
    pub listen_accuracy: f64,
    /// Reward of listening (classic −1).
    pub listen_reward: f64,
    /// Reward of opening the door without the tiger (classic +10).
    pub treasure_reward: f64,
    /// Reward of opening the tiger's door (classic −100).
    pub tiger_reward: f64,
    /// Discount factor γ (classic 0.95).
    pub discount: f64,
}

impl Default for TigerConfig {
    fn default() -> Self {
        Self { listen_accuracy: 0.85, listen_reward: -1.0, treasure_reward: 10.0, tiger_reward: -100.0, discount: 0.95 }
    }
}

/// The Tiger POMDP. Actions: [`LISTEN`], [`OPEN_LEFT`], [`OPEN_RIGHT`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tiger {
    config: TigerConfig,
}

impl Tiger {
    /// A Tiger problem with the given parameters: the accuracy must be a probability, the
    /// discount in (0, 1] and the rewards finite.
    pub fn new(config: TigerConfig) -> Result<Self, ScenarioError> {
        let bad = |field: &str, problem: &str| Err(ScenarioError::new("tiger config", field, problem));
        if !(0.0..=1.0).contains(&config.listen_accuracy) {
            return bad("listen_accuracy", "must be a probability in [0, 1]");
        }
        if !(config.discount > 0.0 && config.discount <= 1.0) {
            return bad("discount", "must be in (0, 1]");
        }
        for (field, r) in [
            ("listen_reward", config.listen_reward),
            ("treasure_reward", config.treasure_reward),
            ("tiger_reward", config.tiger_reward),
        ] {
            if !r.is_finite() {
                return bad(field, "must be finite");
            }
        }
        Ok(Self { config })
    }

    pub fn config(&self) -> &TigerConfig {
        &self.config
    }

    fn random_door(rng: &mut Rng) -> Door {
        if rng::uniform(rng) < 0.5 { Door::Left } else { Door::Right }
    }
}

impl Pomdp for Tiger {
    type State = Door;
    type Observation = TigerObservation;

    fn num_actions(&self) -> usize {
        3
    }

    fn action_name(&self, action: ActionId) -> String {
        match action {
            LISTEN => "listen".into(),
            OPEN_LEFT => "open-left".into(),
            OPEN_RIGHT => "open-right".into(),
            _ => format!("a{action}"),
        }
    }

    fn discount(&self) -> f64 {
        self.config.discount
    }

    fn reward_range(&self) -> (f64, f64) {
        let c = &self.config;
        let rewards = [c.listen_reward, c.treasure_reward, c.tiger_reward];
        (rewards.iter().copied().fold(f64::INFINITY, f64::min), rewards.iter().copied().fold(f64::NEG_INFINITY, f64::max))
    }

    fn sample_initial_state(&self, rng: &mut Rng) -> Result<Door, ModelError> {
        Ok(Self::random_door(rng))
    }

    #[inline]
    fn step(&self, state: &Door, action: ActionId, rng: &mut Rng) -> Result<Step<Door, TigerObservation>, ModelError> {
        let opened = match action {
            LISTEN => {
                let heard = if rng::uniform(rng) < self.config.listen_accuracy { *state } else { state.other() };
                return Ok(Step {
                    state: *state,
                    observation: TigerObservation::heard(heard),
                    reward: self.config.listen_reward,
                    terminal: false,
                });
            }
            OPEN_LEFT => Door::Left,
            OPEN_RIGHT => Door::Right,
            _ => return Err(ModelError::InvalidAction { action, num_actions: 3 }),
        };
        let reward = if opened == *state { self.config.tiger_reward } else { self.config.treasure_reward };
        Ok(Step { state: Self::random_door(rng), observation: TigerObservation::Nothing, reward, terminal: false })
    }

    fn observation_probability(
        &self,
        next_state: &Door,
        action: ActionId,
        observation: &TigerObservation,
    ) -> Result<Option<f64>, ModelError> {
        self.check_action(action)?;
        let p = match (action, observation) {
            (LISTEN, TigerObservation::Nothing) => 0.0,
            (LISTEN, o) if *o == TigerObservation::heard(*next_state) => self.config.listen_accuracy,
            (LISTEN, _) => 1.0 - self.config.listen_accuracy,
            (_, TigerObservation::Nothing) => 1.0,
            (_, _) => 0.0,
        };
        Ok(Some(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::ParticleBelief;

    const N: usize = 200_000;

    /// Tolerance for a frequency estimated from `N` Bernoulli draws with probability `p`:
    /// five standard deviations, so a correct model fails with probability < 1e-6 (and the seeds
    /// are fixed anyway), while an error of a percentage point would be caught.
    fn tolerance(p: f64) -> f64 {
        5.0 * (p * (1.0 - p) / N as f64).sqrt()
    }

    #[test]
    fn listening_is_85_percent_accurate_and_costs_one() {
        let tiger = Tiger::default();
        let mut rng = rng::seeded(11);
        for door in [Door::Left, Door::Right] {
            let mut correct = 0;
            for _ in 0..N {
                let s = tiger.step(&door, LISTEN, &mut rng).unwrap();
                assert_eq!(s.state, door, "listening does not move the tiger");
                assert_eq!(s.reward, -1.0);
                assert!(!s.terminal);
                assert_ne!(s.observation, TigerObservation::Nothing);
                correct += usize::from(s.observation == TigerObservation::heard(door));
            }
            let f = correct as f64 / N as f64;
            // tolerance(0.85) = 5·sqrt(0.85·0.15/2e5) = 0.0040.
            assert!((f - 0.85).abs() < tolerance(0.85), "accuracy {f}");
        }
    }

    #[test]
    fn opening_rewards_and_resets_uniformly() {
        let tiger = Tiger::default();
        let mut rng = rng::seeded(12);
        let mut left_after = 0;
        for i in 0..N {
            let door = if i % 2 == 0 { Door::Left } else { Door::Right };
            let s = tiger.step(&door, OPEN_LEFT, &mut rng).unwrap();
            assert_eq!(s.reward, if door == Door::Left { -100.0 } else { 10.0 });
            assert_eq!(s.observation, TigerObservation::Nothing);
            assert!(!s.terminal, "the classic Tiger is infinite-horizon");
            left_after += usize::from(s.state == Door::Left);
            let s = tiger.step(&door, OPEN_RIGHT, &mut rng).unwrap();
            assert_eq!(s.reward, if door == Door::Right { -100.0 } else { 10.0 });
        }
        let f = left_after as f64 / N as f64;
        // tolerance(0.5) = 0.0056.
        assert!((f - 0.5).abs() < tolerance(0.5), "reset put the tiger left {f} of the time");
    }

    #[test]
    fn observation_probability_is_exact_and_normalised() {
        let tiger = Tiger::default();
        use TigerObservation::*;
        let p = |s, a, o| tiger.observation_probability(&s, a, &o).unwrap().unwrap();
        assert_eq!(p(Door::Left, LISTEN, HeardLeft), 0.85);
        assert!((p(Door::Left, LISTEN, HeardRight) - 0.15).abs() < 1e-15);
        assert_eq!(p(Door::Right, LISTEN, HeardRight), 0.85);
        assert_eq!(p(Door::Right, LISTEN, Nothing), 0.0);
        assert_eq!(p(Door::Right, OPEN_LEFT, Nothing), 1.0);
        assert_eq!(p(Door::Left, OPEN_RIGHT, HeardLeft), 0.0);
        for s in [Door::Left, Door::Right] {
            for a in 0..3 {
                let total: f64 = [HeardLeft, HeardRight, Nothing].into_iter().map(|o| p(s, a, o)).sum();
                assert!((total - 1.0).abs() < 1e-12);
            }
        }
        assert!(tiger.observation_probability(&Door::Left, 3, &Nothing).is_err());
    }

    #[test]
    fn belief_after_two_consistent_hearings_matches_bayes() {
        let tiger = Tiger::default();
        let mut rng = rng::seeded(13);
        let b0 = ParticleBelief::initial(&tiger, 50_000, &mut rng).unwrap();
        let (b1, _) = b0.update_by_importance(&tiger, LISTEN, &TigerObservation::HeardRight, 50_000, &mut rng).unwrap();
        let (b2, _) = b1.update_by_importance(&tiger, LISTEN, &TigerObservation::HeardRight, 50_000, &mut rng).unwrap();
        let right = b2.particles().iter().filter(|d| **d == Door::Right).count() as f64 / 50_000.0;
        // 0.85² / (0.85² + 0.15²) = 0.9698; resampling noise sd ≈ sqrt(0.03·0.97/5e4)·√2 ≈ 0.001.
        assert!((right - 0.9698).abs() < 0.006, "{right}");
        // Opening resets the belief to uniform whatever it was.
        let (b3, _) = b2.update_by_importance(&tiger, OPEN_LEFT, &TigerObservation::Nothing, 50_000, &mut rng).unwrap();
        let right = b3.particles().iter().filter(|d| **d == Door::Right).count() as f64 / 50_000.0;
        assert!((right - 0.5).abs() < 0.012, "{right}");
    }

    #[test]
    fn same_seed_same_trajectory() {
        let tiger = Tiger::default();
        let run = |seed| {
            let mut rng = rng::seeded(seed);
            let mut s = tiger.sample_initial_state(&mut rng).unwrap();
            let mut out = Vec::new();
            for t in 0..200 {
                let step = tiger.step(&s, [LISTEN, LISTEN, OPEN_LEFT, OPEN_RIGHT][t % 4], &mut rng).unwrap();
                s = step.state;
                out.push((step.state, step.observation, step.reward.to_bits()));
            }
            out
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5), run(6));
    }

    #[test]
    fn config_is_validated_and_defaults_are_classic() {
        let c = TigerConfig::default();
        assert_eq!((c.listen_accuracy, c.listen_reward, c.treasure_reward, c.tiger_reward, c.discount), (0.85, -1.0, 10.0, -100.0, 0.95));
        let tiger = Tiger::default();
        assert_eq!(tiger.reward_range(), (-100.0, 10.0));
        assert_eq!(tiger.discount(), 0.95);
        assert_eq!(tiger.num_actions(), 3);
        assert!(Tiger::new(TigerConfig { listen_accuracy: 1.2, ..c }).is_err());
        assert!(Tiger::new(TigerConfig { discount: 0.0, ..c }).is_err());
        assert!(Tiger::new(TigerConfig { tiger_reward: f64::NAN, ..c }).is_err());
        let err = tiger.step(&Door::Left, 3, &mut rng::seeded(1)).unwrap_err();
        assert_eq!(err, ModelError::InvalidAction { action: 3, num_actions: 3 });
    }
}
