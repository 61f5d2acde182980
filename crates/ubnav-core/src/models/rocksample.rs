//! RockSample(n, k) (Smith & Simmons 2004, "Heuristic search value iteration for POMDPs"), in the
//! form used by POMCP (Silver & Veness 2010) and DESPOT (Somani et al. 2013).
//!
//! A rover on an n×n grid knows its position; k rocks lie at known cells, each good or bad
//! (independently ½ at the start). Actions, in this order: north, south, east, west, sample,
//! check₀ … check_{k−1} (5 + k). Moving off the east edge exits (+10, terminal). Sampling the
//! rock under the rover gives +10 if it is good (it then becomes bad) and −10 if it is bad.
//! check_i reports good/bad, correct with probability η = (1 + 2^(−d/d₀))/2 where d is the
//! Euclidean distance to rock i and d₀ = 20 the half-efficiency distance. γ = 0.95. The start is
//! (0, ⌊n/2⌋), with x growing east and y growing north.
//!
//! # Choices where the published codes differ or say nothing
//!
//! * **Walls.** Moving north/south/west off the grid is not a legal action; if a solver forces it
//!   anyway it is a no-op with reward 0. Silver's and DESPOT's codes give −100 there, but only as
//!   a guard (Silver asserts it never happens: those moves are excluded from `GenerateLegal`); the
//!   problem itself has rewards in [−10, 10], which is also the range Silver's code reports for
//!   the exploration constant (`RewardRange = 20`). Keeping the guard out keeps
//!   [`Pomdp::reward_range`] honest at (−10, 10).
//! * **Sampling where there is no rock, or a rock already sampled** is not legal either (as in
//!   Silver's `GenerateLegal`); forced, it costs −10 like sampling a bad rock (the brief's
//!   definition; Silver and DESPOT use the −100 guard here too). A sampled rock is bad, as in the
//!   original problem, and checking it is not legal (it carries no information).
//! * **The (15, 15) layout.** Neither Silver's nor DESPOT's code has a hand-written (15, 15)
//!   layout; see [`RockSampleLayout::standard`] for the one used here and where it comes from.
//!
//! # State and the evidence carried for domain knowledge
//!
//! [`RockSampleState`] is `Copy`: position as two `u8`, the good-rock and sampled-rock bitmasks
//! as `u16` (so k ≤ 16, which covers every standard instance), and per rock one byte of
//! *evidence* and the log-likelihood ratio of its checks. Silver's preferred actions decide from
//! the history of check results (how many checks of each rock said good minus said bad, how many
//! checks were made, and whether a check was certain); the local transforms need the posterior
//! of a rock's quality given all its checks, which is the prior ½ times that ratio (the checks
//! of one rock depend on that rock only, and the rover's positions are known). Since the solvers
//! here see states, not histories, every state carries both summaries: `step` updates the
//! checked rock's, on check actions only. Because all particles of a belief share the real
//! history and rejection-based belief updates keep only successors whose observation equals the
//! real one, the evidence of every particle equals the real history's. An importance-weighted
//! update (`ParticleBelief::update_by_importance`) does not give that guarantee: a successor keeps
//! the evidence of the observation it simulated, which may differ from the real one.

use std::sync::OnceLock;

use crate::error::{ModelError, ScenarioError};
use crate::pomdp::{ActionId, Pomdp, Step};
use crate::rng::{self, Rng};

pub const NORTH: ActionId = 0;
pub const SOUTH: ActionId = 1;
pub const EAST: ActionId = 2;
pub const WEST: ActionId = 3;
pub const SAMPLE: ActionId = 4;
/// The first check action: `check(i) = CHECK_0 + i`.
pub const CHECK_0: ActionId = 5;

/// The action that checks rock `rock`.
#[inline]
pub const fn check(rock: usize) -> ActionId {
    CHECK_0 + rock
}

/// The most rocks a state can hold (bitmasks are `u16`, evidence is one byte per rock).
pub const MAX_ROCKS: usize = 16;

/// Position marker of the absorbing state after the exit.
const EXITED: u8 = u8::MAX;

/// What the rover perceives: nothing after moves and samples, a sensor reading after a check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RockObservation {
    None,
    Good,
    Bad,
}

/// The sensor efficiency η(d) = (1 + 2^(−d/d₀)) / 2: the probability that a check at distance `d`
/// reports the rock's true quality.
pub fn sensor_efficiency(distance: f64, half_efficiency_distance: f64) -> f64 {
    0.5 * (1.0 + (-distance / half_efficiency_distance).exp2())
}

/// The parameters of RockSample. [`RockSampleConfig::new`] and [`Default`] (RockSample(7, 8))
/// give the standard constants of Smith & Simmons (2004) as used by POMCP and DESPOT.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RockSampleConfig {
    /// Grid side n (1 ≤ n ≤ 254).
    pub size: usize,
    /// Number of rocks k (k ≤ 16).
    pub num_rocks: usize,
    /// Half-efficiency distance d₀ of the sensor (standard 20).
    pub half_efficiency_distance: f64,
    /// Reward for moving off the east edge (standard +10).
    pub exit_reward: f64,
    /// Reward for sampling a good rock (standard +10).
    pub good_sample_reward: f64,
    /// Reward for sampling a bad rock, or where sampling is pointless (standard −10).
    pub bad_sample_reward: f64,
    /// Discount factor γ (standard 0.95).
    pub discount: f64,
    /// Seed of the generated layout when (n, k) has no standard one.
    pub layout_seed: u64,
}

impl RockSampleConfig {
    /// RockSample(n, k) with the standard constants.
    pub fn new(size: usize, num_rocks: usize) -> Self {
        Self {
            size,
            num_rocks,
            half_efficiency_distance: 20.0,
            exit_reward: 10.0,
            good_sample_reward: 10.0,
            bad_sample_reward: -10.0,
            discount: 0.95,
            layout_seed: 0,
        }
    }
}

impl Default for RockSampleConfig {
    fn default() -> Self {
        Self::new(7, 8)
    }
}

/// Where the rover starts and where the rocks lie, as `(x, y)` cells.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RockSampleLayout {
    pub size: usize,
    pub start: (u8, u8),
    pub rocks: Vec<(u8, u8)>,
}

/// RockSample(7, 8): rock cells and start (0, 3) as in `Init_7_8` of Silver's POMCP
/// `rocksample.cpp` and DESPOT's `base_rock_sample.cpp` (both say "equivalent to
/// RockSample_7_8.pomdpx", Smith's instance). Same `(x, y)` convention as here.
const ROCKS_7_8: [(u8, u8); 8] = [(2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6)];
/// RockSample(11, 11): as in `Init_11_11` of the same two files; start (0, 5).
const ROCKS_11_11: [(u8, u8); 11] =
    [(0, 3), (0, 7), (1, 8), (2, 4), (3, 3), (3, 8), (4, 3), (5, 8), (6, 1), (9, 3), (9, 9)];
/// RockSample(15, 15): Silver's POMCP has no hand-written layout for it; its `InitGeneral` draws
/// the rocks with `srand(0)` and `COORD(rand() % 15, rand() % 15)` (redrawing occupied cells),
/// start (0, 7). These are the cells that code produces with glibc's `rand` and GCC, which
/// evaluates the two constructor arguments right to left (so the first draw is y); regenerated
/// here with a 10-line C++ program on glibc; presumably the layout of the POMCP paper's (15, 15)
/// runs, if they were built with GCC on glibc (the paper does not print it).
/// DESPOT's (15, 15) is also generated (by its own RNG); other codes hard-code different layouts
/// (for example an old DESPOT-derived Julia port reuses the 11×11 cells plus four), so results on
/// (15, 15) are only comparable when the layout is stated.
const ROCKS_15_15: [(u8, u8); 15] = [
    (1, 13),
    (10, 12),
    (10, 8),
    (12, 1),
    (1, 9),
    (7, 2),
    (4, 5),
    (1, 8),
    (6, 0),
    (1, 7),
    (8, 11),
    (9, 12),
    (5, 2),
    (13, 2),
    (10, 7),
];

impl RockSampleLayout {
    /// The published layout of RockSample(7, 8), (11, 11) or (15, 15); `None` for other (n, k).
    pub fn standard(size: usize, num_rocks: usize) -> Option<Self> {
        let (start, rocks): ((u8, u8), &[(u8, u8)]) = match (size, num_rocks) {
            (7, 8) => ((0, 3), &ROCKS_7_8),
            (11, 11) => ((0, 5), &ROCKS_11_11),
            (15, 15) => ((0, 7), &ROCKS_15_15),
            _ => return None,
        };
        Some(Self { size, start, rocks: rocks.to_vec() })
    }

    /// A seeded random layout: start (0, ⌊n/2⌋), rocks on distinct cells other than the start.
    /// Needs `k < n²` and `n ≤ 254`.
    pub fn random(size: usize, num_rocks: usize, seed: u64) -> Result<Self, ScenarioError> {
        if size == 0 || size > 254 {
            return Err(ScenarioError::new("rocksample config", "size", "must be in 1..=254"));
        }
        if num_rocks >= size * size {
            return Err(ScenarioError::new("rocksample config", "num_rocks", "needs fewer rocks than cells"));
        }
        let start = (0u8, (size / 2) as u8);
        let mut rng = rng::seeded(seed);
        let mut rocks = Vec::with_capacity(num_rocks);
        while rocks.len() < num_rocks {
            let cell = (rng::index(&mut rng, size) as u8, rng::index(&mut rng, size) as u8);
            if cell != start && !rocks.contains(&cell) {
                rocks.push(cell);
            }
        }
        Ok(Self { size, start, rocks })
    }
}

/// Evidence about one rock from the check results seen so far, as Silver's knowledge uses it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RockEvidence {
    /// Checks that said good minus checks that said bad, saturating at −8 and +7.
    pub count: i8,
    /// Number of checks, saturating at 15; a check at distance 0 (always right) sets it to 15
    /// so that the knowledge never checks that rock again (Silver: `ProbValuable` is 0 or 1).
    pub measured: u8,
}

/// A RockSample state: rover position, rock qualities, sampled rocks and per-rock evidence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RockSampleState {
    x: u8,
    y: u8,
    good: u16,
    sampled: u16,
    /// Per rock: high nibble = count (two's complement), low nibble = measured.
    evidence: [u8; MAX_ROCKS],
    /// Per rock: ln P(its checks | good) / P(its checks | bad), ±∞ after a certain check.
    log_odds: [f32; MAX_ROCKS],
}

impl RockSampleState {
    /// The rover's cell, or `None` after the exit.
    pub fn position(&self) -> Option<(u8, u8)> {
        (!self.exited()).then_some((self.x, self.y))
    }

    pub fn exited(&self) -> bool {
        self.x == EXITED
    }

    pub fn is_good(&self, rock: usize) -> bool {
        self.good >> rock & 1 == 1
    }

    pub fn is_sampled(&self, rock: usize) -> bool {
        self.sampled >> rock & 1 == 1
    }

    /// Bit i: rock i is good.
    pub fn good_mask(&self) -> u16 {
        self.good
    }

    pub fn evidence(&self, rock: usize) -> RockEvidence {
        let byte = self.evidence[rock];
        RockEvidence { count: (byte as i8) >> 4, measured: byte & 0x0f }
    }

    /// ln P(rock's checks so far | good) / P(… | bad): the log posterior odds of `rock` being
    /// good (the prior is ½).
    pub fn log_odds(&self, rock: usize) -> f64 {
        f64::from(self.log_odds[rock])
    }

    /// Records a check of `rock` whose reading is right with log odds `log_odds` (ln η/(1 − η)).
    #[inline]
    fn record_check(&mut self, rock: usize, said_good: bool, log_odds: f32) {
        let certain = log_odds == f32::INFINITY;
        self.log_odds[rock] += if said_good { log_odds } else { -log_odds };
        let RockEvidence { count, measured } = self.evidence(rock);
        let count = if said_good { (count + 1).min(7) } else { (count - 1).max(-8) };
        let measured = if certain { 15 } else { (measured + 1).min(15) };
        self.evidence[rock] = ((count as u8) << 4) | measured;
    }
}

/// The RockSample POMDP. See the module documentation for the rules and the choices made.
#[derive(Debug, Clone)]
pub struct RockSample {
    config: RockSampleConfig,
    layout: RockSampleLayout,
    n: u8,
    /// Rock index at each cell `y·n + x`, or −1.
    rock_at: Vec<i8>,
    /// η at cell `c` for rock `r`, at `c·k + r`.
    efficiency: Vec<f64>,
    /// ln η/(1 − η) at the same index: a reading's weight of evidence (+∞ for η = 1).
    log_odds: Vec<f32>,
    /// All-rocks mask.
    all: u16,
    /// The fully observed MDP's optimal values, built on first use.
    mdp_values: OnceLock<Vec<f64>>,
}

impl RockSample {
    /// RockSample(n, k) with its standard layout, or a layout generated from `layout_seed` when
    /// (n, k) has none.
    pub fn new(config: RockSampleConfig) -> Result<Self, ScenarioError> {
        let layout = match RockSampleLayout::standard(config.size, config.num_rocks) {
            Some(layout) => layout,
            None => RockSampleLayout::random(config.size, config.num_rocks, config.layout_seed)?,
        };
        Self::with_layout(config, layout)
    }

    /// RockSample with an explicit layout (its size and rock count must match the config).
    pub fn with_layout(config: RockSampleConfig, layout: RockSampleLayout) -> Result<Self, ScenarioError> {
        let bad = |field: &str, problem: String| Err(ScenarioError::new("rocksample config", field, problem));
        let n = config.size;
        if n == 0 || n > 254 {
            return bad("size", format!("{n} is not in 1..=254"));
        }
        if config.num_rocks > MAX_ROCKS {
            return bad("num_rocks", format!("{} exceeds the maximum of {MAX_ROCKS}", config.num_rocks));
        }
        if layout.size != n || layout.rocks.len() != config.num_rocks {
            return bad("layout", format!("layout is {}×{} with {} rocks, config says {n}×{n} with {}", layout.size, layout.size, layout.rocks.len(), config.num_rocks));
        }
        if !(config.discount > 0.0 && config.discount < 1.0) {
            return bad("discount", "must be in (0, 1): the exit is optional, so γ = 1 has no finite values".into());
        }
        if config.half_efficiency_distance.is_nan() || config.half_efficiency_distance <= 0.0 {
            return bad("half_efficiency_distance", "must be positive".into());
        }
        // The closed-form MDP values assume that exiting and good samples are worth having and
        // bad samples are not.
        let (exit, good, bad_sample) = (config.exit_reward, config.good_sample_reward, config.bad_sample_reward);
        let finite = exit.is_finite() && good.is_finite() && bad_sample.is_finite();
        if !finite || exit < 0.0 || good < 0.0 || bad_sample > 0.0 {
            return bad("rewards", "need finite exit ≥ 0, good sample ≥ 0 and bad sample ≤ 0".into());
        }
        let inside = |(x, y): (u8, u8)| (x as usize) < n && (y as usize) < n;
        if !inside(layout.start) {
            return bad("layout.start", format!("{:?} is outside the grid", layout.start));
        }
        let k = config.num_rocks;
        let mut rock_at = vec![-1i8; n * n];
        for (i, &(x, y)) in layout.rocks.iter().enumerate() {
            if !inside((x, y)) {
                return bad("layout.rocks", format!("rock {i} at {:?} is outside the grid", (x, y)));
            }
            let cell = y as usize * n + x as usize;
            if rock_at[cell] >= 0 {
                return bad("layout.rocks", format!("rocks {} and {i} share cell {:?}", rock_at[cell], (x, y)));
            }
            rock_at[cell] = i as i8;
        }
        let mut efficiency = vec![0.0; n * n * k];
        for y in 0..n {
            for x in 0..n {
                for (r, &(rx, ry)) in layout.rocks.iter().enumerate() {
                    let d = ((x as f64 - rx as f64).powi(2) + (y as f64 - ry as f64).powi(2)).sqrt();
                    efficiency[(y * n + x) * k + r] = sensor_efficiency(d, config.half_efficiency_distance);
                }
            }
        }
        let log_odds = efficiency.iter().map(|&eta| (eta / (1.0 - eta)).ln() as f32).collect();
        let all = if k == 16 { u16::MAX } else { (1u16 << k) - 1 };
        Ok(Self { config, layout, n: n as u8, rock_at, efficiency, log_odds, all, mdp_values: OnceLock::new() })
    }

    pub fn config(&self) -> &RockSampleConfig {
        &self.config
    }

    pub fn layout(&self) -> &RockSampleLayout {
        &self.layout
    }

    pub fn num_rocks(&self) -> usize {
        self.config.num_rocks
    }

    /// The sensor efficiency for rock `rock` seen from cell `(x, y)`.
    pub fn efficiency(&self, x: u8, y: u8, rock: usize) -> f64 {
        self.efficiency[self.cell(x, y) * self.num_rocks() + rock]
    }

    /// A state at `(x, y)` with the given good-rock mask, nothing sampled and no evidence.
    pub fn state_at(&self, x: u8, y: u8, good: u16) -> RockSampleState {
        RockSampleState { x, y, good: good & self.all, sampled: 0, evidence: [0; MAX_ROCKS], log_odds: [0.0; MAX_ROCKS] }
    }

    #[inline]
    fn cell(&self, x: u8, y: u8) -> usize {
        y as usize * self.n as usize + x as usize
    }

    #[inline]
    fn rock_under(&self, state: &RockSampleState) -> Option<usize> {
        let r = self.rock_at[self.cell(state.x, state.y)];
        (r >= 0).then_some(r as usize)
    }

    /// The optimal value of the fully observed MDP for every (good mask, cell), at
    /// `mask · n² + cell`. Built on first use: O(2^k · n² · k) time, 2^k · n² values (f64).
    ///
    /// With the rocks' qualities known, checks are worthless and moves are deterministic and free
    /// on an open grid, so from cell p with good set m the optimal plan walks straight (Manhattan
    /// distance) to its next reward: the east edge, worth `exit · γ^(n−1−x)`, or a good rock r at
    /// distance d, worth `γ^d · (good + γ · V(r, m∖r))`. V(·, m) only needs values of smaller
    /// masks, so masks are filled in increasing order.
    pub fn mdp_values(&self) -> &[f64] {
        self.mdp_values.get_or_init(|| {
            let n = self.n as usize;
            let k = self.num_rocks();
            let cells = n * n;
            let gamma = self.config.discount;
            let powers: Vec<f64> = (0..=2 * n).map(|d| gamma.powi(d as i32)).collect();
            let rocks: Vec<(usize, usize, usize)> =
                self.layout.rocks.iter().map(|&(x, y)| (x as usize, y as usize, y as usize * n + x as usize)).collect();
            let mut values = vec![0.0; (1usize << k) * cells];
            // After-sample value of each rock in the current mask: good + γ V(rock cell, m∖r).
            let mut sample_value = vec![0.0; k];
            for mask in 0..(1usize << k) {
                for (r, &(_, _, rc)) in rocks.iter().enumerate() {
                    if mask >> r & 1 == 1 {
                        let rest = mask & !(1 << r);
                        sample_value[r] = self.config.good_sample_reward + gamma * values[rest * cells + rc];
                    }
                }
                let row = &mut values[mask * cells..(mask + 1) * cells];
                for y in 0..n {
                    for x in 0..n {
                        let mut v = self.config.exit_reward * powers[n - 1 - x];
                        let mut bits = mask;
                        while bits != 0 {
                            let r = bits.trailing_zeros() as usize;
                            bits &= bits - 1;
                            let (rx, ry, _) = rocks[r];
                            let d = rx.abs_diff(x) + ry.abs_diff(y);
                            v = v.max(powers[d] * sample_value[r]);
                        }
                        row[y * n + x] = v;
                    }
                }
            }
            values
        })
    }

    fn observation_of(&self, state: &RockSampleState, action: ActionId) -> Option<(usize, f64)> {
        (action >= CHECK_0 && !state.exited()).then(|| {
            let rock = action - CHECK_0;
            (rock, self.efficiency(state.x, state.y, rock))
        })
    }
}

impl RockSample {
    /// Bit `a` set when action `a` is legal: moves that stay on the grid (east always: it may
    /// exit), sampling an unsampled rock underfoot, checking unsampled rocks; after the exit
    /// every action (the state is absorbing).
    #[inline(always)]
    fn legal_mask(&self, state: &RockSampleState) -> u32 {
        if state.exited() {
            return (1u32 << self.num_actions()) - 1;
        }
        let on_rock = self.rock_under(state).is_some_and(|r| !state.is_sampled(r));
        u32::from(state.y + 1 < self.n) << NORTH
            | u32::from(state.y > 0) << SOUTH
            | 1 << EAST
            | u32::from(state.x > 0) << WEST
            | u32::from(on_rock) << SAMPLE
            | u32::from(!state.sampled & self.all) << CHECK_0
    }
}

impl Pomdp for RockSample {
    type State = RockSampleState;
    type Observation = RockObservation;

    fn num_actions(&self) -> usize {
        CHECK_0 + self.num_rocks()
    }

    fn action_name(&self, action: ActionId) -> String {
        match action {
            NORTH => "north".into(),
            SOUTH => "south".into(),
            EAST => "east".into(),
            WEST => "west".into(),
            SAMPLE => "sample".into(),
            a => format!("check-{}", a - CHECK_0),
        }
    }

    fn discount(&self) -> f64 {
        self.config.discount
    }

    fn reward_range(&self) -> (f64, f64) {
        let c = &self.config;
        (c.bad_sample_reward.min(0.0), c.exit_reward.max(c.good_sample_reward).max(0.0))
    }

    fn sample_initial_state(&self, rng: &mut Rng) -> Result<RockSampleState, ModelError> {
        let bits: u64 = rand::Rng::next_u64(rng);
        let (x, y) = self.layout.start;
        Ok(self.state_at(x, y, bits as u16))
    }

    #[inline(always)]
    fn step(
        &self,
        state: &RockSampleState,
        action: ActionId,
        rng: &mut Rng,
    ) -> Result<Step<RockSampleState, RockObservation>, ModelError> {
        let mut s = *state;
        let mut reward = 0.0;
        let mut observation = RockObservation::None;
        let mut terminal = false;
        if s.exited() {
            self.check_action(action)?;
            return Ok(Step { state: s, observation, reward, terminal: true });
        }
        match action {
            NORTH => {
                if s.y + 1 < self.n {
                    s.y += 1;
                }
            }
            SOUTH => s.y = s.y.saturating_sub(1),
            EAST => {
                if s.x + 1 < self.n {
                    s.x += 1;
                } else {
                    s.x = EXITED;
                    reward = self.config.exit_reward;
                    terminal = true;
                }
            }
            WEST => s.x = s.x.saturating_sub(1),
            SAMPLE => {
                reward = self.config.bad_sample_reward;
                if let Some(r) = self.rock_under(&s) {
                    let bit = 1u16 << r;
                    if s.good & bit != 0 {
                        reward = self.config.good_sample_reward;
                    }
                    s.good &= !bit;
                    s.sampled |= bit;
                    s.log_odds[r] = f32::NEG_INFINITY;
                }
            }
            a if a < self.num_actions() => {
                let rock = a - CHECK_0;
                let at = self.cell(s.x, s.y) * self.num_rocks() + rock;
                let correct = rng::uniform(rng) < self.efficiency[at];
                let said_good = s.is_good(rock) == correct;
                observation = if said_good { RockObservation::Good } else { RockObservation::Bad };
                s.record_check(rock, said_good, self.log_odds[at]);
            }
            _ => return Err(ModelError::InvalidAction { action, num_actions: self.num_actions() }),
        }
        Ok(Step { state: s, observation, reward, terminal })
    }

    fn legal_actions(&self, state: &RockSampleState, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        out.clear();
        let mut mask = self.legal_mask(state);
        while mask != 0 {
            out.push(mask.trailing_zeros() as ActionId);
            mask &= mask - 1;
        }
        Ok(())
    }

    /// Rejection from `0..num_actions()` against the legal mask: no list per rollout step.
    #[inline(always)]
    fn sample_legal_action(&self, state: &RockSampleState, rng: &mut Rng, _scratch: &mut Vec<ActionId>) -> Result<Option<ActionId>, ModelError> {
        let mask = self.legal_mask(state);
        loop {
            let a = crate::rng::uniform_index(rng, self.num_actions());
            if mask >> a & 1 == 1 {
                return Ok(Some(a));
            }
        }
    }

    /// Silver's "smart" knowledge for RockSample (POMCP `GeneratePreferred`), from the evidence
    /// in the state: sample the rock underfoot if its checks said good more often than bad;
    /// otherwise, if no unsampled rock has a non-negative count, go east; otherwise move towards
    /// rocks with a non-negative count (never towards rocks believed bad) and check unsampled
    /// rocks that are still uncertain (fewer than 5 checks, |count| < 2, never checked at
    /// distance 0). Never samples a rock believed bad.
    fn preferred_actions(&self, state: &RockSampleState, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        out.clear();
        if state.exited() {
            return Ok(());
        }
        if self.rock_under(state).is_some_and(|r| !state.is_sampled(r) && state.evidence(r).count > 0) {
            out.push(SAMPLE);
            return Ok(());
        }
        let (mut north, mut south, mut east, mut west) = (false, false, false, false);
        let mut any = false;
        let mut unsampled = !state.sampled & self.all;
        while unsampled != 0 {
            let r = unsampled.trailing_zeros() as usize;
            unsampled &= unsampled - 1;
            if state.evidence(r).count >= 0 {
                any = true;
                let (rx, ry) = self.layout.rocks[r];
                north |= ry > state.y;
                south |= ry < state.y;
                east |= rx > state.x;
                west |= rx < state.x;
            }
        }
        if !any {
            out.push(EAST);
            return Ok(());
        }
        if north && state.y + 1 < self.n {
            out.push(NORTH);
        }
        if south && state.y > 0 {
            out.push(SOUTH);
        }
        if east {
            out.push(EAST);
        }
        if west && state.x > 0 {
            out.push(WEST);
        }
        let mut unsampled = !state.sampled & self.all;
        while unsampled != 0 {
            let r = unsampled.trailing_zeros() as usize;
            unsampled &= unsampled - 1;
            let e = state.evidence(r);
            if e.measured < 5 && e.count.abs() < 2 {
                out.push(check(r));
            }
        }
        Ok(())
    }

    /// The exact optimal value of the fully observed problem (TAPIR's default heuristic for
    /// RockSample): an O(1) look-up in [`RockSample::mdp_values`], built on the first call.
    fn heuristic_value(&self, state: &RockSampleState) -> Result<Option<f64>, ModelError> {
        if state.exited() {
            return Ok(Some(0.0));
        }
        let cells = self.n as usize * self.n as usize;
        Ok(Some(self.mdp_values()[state.good as usize * cells + self.cell(state.x, state.y)]))
    }

    /// Silver's `LocalMove`: flip the quality of one random unsampled rock, accepted with the
    /// Metropolis–Hastings ratio min(1, P(flipped | h) / P(state | h)) of the posterior given the
    /// whole history h of that rock's checks, `exp(±log_odds)` (see [`RockSampleState::log_odds`]).
    /// A flip against a certain check (distance 0) is always refused, and the posterior of every
    /// rock is left invariant, so that repeated transforms do not wash earlier checks out.
    /// (Silver redraws the last observation only and accepts when it matches.) `None` when
    /// refused or when no rock is left to flip. The evidence is left as it is: it summarises the
    /// real history, which the flip does not change; so are `action` and `observation`, which
    /// the state's evidence already holds.
    fn local_transform(
        &self,
        state: &RockSampleState,
        action: ActionId,
        _observation: &RockObservation,
        rng: &mut Rng,
    ) -> Result<Option<RockSampleState>, ModelError> {
        self.check_action(action)?;
        let unsampled = !state.sampled & self.all;
        if state.exited() || unsampled == 0 {
            return Ok(None);
        }
        let mut pick = rng::index(rng, unsampled.count_ones() as usize);
        let mut bits = unsampled;
        while pick > 0 {
            bits &= bits - 1;
            pick -= 1;
        }
        let rock = bits.trailing_zeros() as usize;
        let mut flipped = *state;
        flipped.good ^= 1 << rock;
        let towards = if flipped.is_good(rock) { state.log_odds(rock) } else { -state.log_odds(rock) };
        if towards < 0.0 && rng::uniform(rng) >= towards.exp() {
            return Ok(None);
        }
        Ok(Some(flipped))
    }

    fn observation_probability(
        &self,
        next_state: &RockSampleState,
        action: ActionId,
        observation: &RockObservation,
    ) -> Result<Option<f64>, ModelError> {
        self.check_action(action)?;
        let p = match (self.observation_of(next_state, action), observation) {
            (None, RockObservation::None) => 1.0,
            (None, _) | (Some(_), RockObservation::None) => 0.0,
            (Some((rock, eta)), o) => {
                if next_state.is_good(rock) == (*o == RockObservation::Good) {
                    eta
                } else {
                    1.0 - eta
                }
            }
        };
        Ok(Some(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rs(n: usize, k: usize) -> RockSample {
        RockSample::new(RockSampleConfig::new(n, k)).unwrap()
    }

    /// A 2×2 grid with one rock at (0, 0); the start is (0, 1).
    fn tiny() -> RockSample {
        let layout = RockSampleLayout { size: 2, start: (0, 1), rocks: vec![(0, 0)] };
        RockSample::with_layout(RockSampleConfig::new(2, 1), layout).unwrap()
    }

    #[test]
    fn sensor_efficiency_by_hand() {
        assert_eq!(sensor_efficiency(0.0, 20.0), 1.0);
        assert_eq!(sensor_efficiency(20.0, 20.0), 0.75);
        assert_eq!(sensor_efficiency(40.0, 20.0), 0.625);
        // (1 + 2^(−1/2)) / 2 = (1 + 0.7071068) / 2.
        assert!((sensor_efficiency(10.0, 20.0) - 0.853_553_390_593_273_8).abs() < 1e-15);
        // The model's table: rock 3 of RS(7,8) is at (6, 3); from (3, 6) the distance is √18, from
        // (2, 6) it is 5 (a 3-4-5 triangle): η = (1 + 2^(−1/4)) / 2 = 0.920448.
        let m = rs(7, 8);
        assert!((m.efficiency(3, 7 - 1, 3) - sensor_efficiency(18f64.sqrt(), 20.0)).abs() < 1e-15);
        assert!((m.efficiency(2, 6, 3) - 0.920_448_207_626_857).abs() < 1e-12);
        assert_eq!(m.efficiency(6, 3, 3), 1.0);
    }

    #[test]
    fn standard_layouts_match_the_published_ones() {
        let m = rs(7, 8);
        assert_eq!(m.layout().start, (0, 3));
        assert_eq!(m.layout().rocks, vec![(2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6)]);
        assert_eq!(m.num_actions(), 13);
        let m = rs(11, 11);
        assert_eq!(m.layout().start, (0, 5));
        assert_eq!(m.layout().rocks[0], (0, 3));
        assert_eq!(m.layout().rocks[10], (9, 9));
        let m = rs(15, 15);
        assert_eq!(m.layout().start, (0, 7));
        assert_eq!(m.layout().rocks.len(), 15);
        // A generated layout: seeded, distinct, never on the start.
        let a = RockSampleLayout::random(5, 6, 3).unwrap();
        assert_eq!(a, RockSampleLayout::random(5, 6, 3).unwrap());
        assert_ne!(a, RockSampleLayout::random(5, 6, 4).unwrap());
        assert_eq!(a.start, (0, 2));
        for (i, r) in a.rocks.iter().enumerate() {
            assert_ne!(*r, a.start);
            assert!(!a.rocks[..i].contains(r));
        }
        assert!(RockSample::new(RockSampleConfig::new(4, 17)).is_err());
    }

    #[test]
    fn exit_sampling_and_walls() {
        let m = rs(7, 8);
        let mut rng = rng::seeded(1);
        // Exit: east from the last column.
        let s = m.state_at(6, 2, 0);
        let step = m.step(&s, EAST, &mut rng).unwrap();
        assert_eq!((step.reward, step.terminal, step.observation), (10.0, true, RockObservation::None));
        assert!(step.state.exited());
        assert_eq!(m.heuristic_value(&step.state).unwrap(), Some(0.0));
        // East inside the grid moves.
        let step = m.step(&m.state_at(5, 2, 0), EAST, &mut rng).unwrap();
        assert_eq!((step.state.position(), step.reward, step.terminal), (Some((6, 2)), 0.0, false));
        // Sample a good rock: +10, the rock becomes bad and is marked sampled.
        let s = m.state_at(3, 1, 0b0000_0100); // rock 2 at (3, 1), good
        let step = m.step(&s, SAMPLE, &mut rng).unwrap();
        assert_eq!(step.reward, 10.0);
        assert!(!step.state.is_good(2) && step.state.is_sampled(2));
        // Sampling it again (forced) or a bad rock or an empty cell: −10.
        assert_eq!(m.step(&step.state, SAMPLE, &mut rng).unwrap().reward, -10.0);
        assert_eq!(m.step(&m.state_at(3, 1, 0), SAMPLE, &mut rng).unwrap().reward, -10.0);
        assert_eq!(m.step(&m.state_at(4, 1, 0xff), SAMPLE, &mut rng).unwrap().reward, -10.0);
        // Walls: no-ops with reward 0 when forced, and not legal.
        let corner = m.state_at(0, 0, 0);
        for a in [SOUTH, WEST] {
            let step = m.step(&corner, a, &mut rng).unwrap();
            assert_eq!((step.state, step.reward, step.terminal), (corner, 0.0, false));
        }
        let mut legal = Vec::new();
        m.legal_actions(&corner, &mut legal).unwrap();
        assert_eq!(legal, vec![NORTH, EAST, 5, 6, 7, 8, 9, 10, 11, 12]);
        // On rock 7 at (1, 6), the top row: no north, sampling legal until it is sampled.
        let top = m.state_at(1, 6, 0);
        m.legal_actions(&top, &mut legal).unwrap();
        assert_eq!(&legal[..5], &[SOUTH, EAST, WEST, SAMPLE, 5]);
        let sampled = m.step(&top, SAMPLE, &mut rng).unwrap().state;
        m.legal_actions(&sampled, &mut legal).unwrap();
        assert_eq!(legal, vec![SOUTH, EAST, WEST, 5, 6, 7, 8, 9, 10, 11]);
        assert!(m.step(&corner, 13, &mut rng).is_err());
        assert_eq!(m.reward_range(), (-10.0, 10.0));
    }

    #[test]
    fn sampled_legal_actions_are_uniform_over_the_legal_list() {
        let m = RockSample::new(RockSampleConfig::new(7, 8)).unwrap();
        let mut rng = rng::seeded(21);
        let mut scratch = Vec::new();
        let mut legal = Vec::new();
        let mut state = m.sample_initial_state(&mut rng).unwrap();
        for _ in 0..300 {
            m.legal_actions(&state, &mut legal).unwrap();
            let mut counts = vec![0usize; m.num_actions()];
            let draws = 2000;
            for _ in 0..draws {
                counts[m.sample_legal_action(&state, &mut rng, &mut scratch).unwrap().unwrap()] += 1;
            }
            for (a, c) in counts.iter().enumerate() {
                if legal.contains(&a) {
                    // Binomial(2000, 1/|legal|): 6 standard deviations.
                    let p = 1.0 / legal.len() as f64;
                    let sd = (draws as f64 * p * (1.0 - p)).sqrt();
                    assert!((*c as f64 - draws as f64 * p).abs() < 6.0 * sd, "action {a}: {c} of {draws}");
                } else {
                    assert_eq!(*c, 0, "illegal action {a} drawn in {state:?}");
                }
            }
            let a = legal[rng::index(&mut rng, legal.len())];
            let step = m.step(&state, a, &mut rng).unwrap();
            state = if step.terminal { m.sample_initial_state(&mut rng).unwrap() } else { step.state };
        }
    }

    #[test]
    fn check_frequencies_match_efficiency() {
        let m = rs(7, 8);
        let mut rng = rng::seeded(2);
        // Rock 3 at (6, 3) seen from (0, 3): d = 6, η = (1 + 2^(−0.3)) / 2 = 0.906126.
        let eta = sensor_efficiency(6.0, 20.0);
        let s = m.state_at(0, 3, 1 << 3);
        let n = 200_000;
        let good = (0..n).filter(|_| m.step(&s, check(3), &mut rng).unwrap().observation == RockObservation::Good).count();
        // 5 sd of a binomial proportion: 5·sqrt(0.906·0.094/2e5) = 0.0033.
        assert!((good as f64 / n as f64 - eta).abs() < 0.0033, "{}", good as f64 / n as f64);
        let p = |s: &RockSampleState, o| m.observation_probability(s, check(3), &o).unwrap().unwrap();
        assert_eq!(p(&s, RockObservation::Good), eta);
        assert!((p(&m.state_at(0, 3, 0), RockObservation::Good) - (1.0 - eta)).abs() < 1e-15);
        assert_eq!(p(&s, RockObservation::None), 0.0);
        assert_eq!(m.observation_probability(&s, NORTH, &RockObservation::None).unwrap(), Some(1.0));
        assert_eq!(m.observation_probability(&s, SAMPLE, &RockObservation::Bad).unwrap(), Some(0.0));
    }

    #[test]
    fn evidence_is_recorded_per_check() {
        let m = rs(7, 8);
        let mut rng = rng::seeded(3);
        let mut s = m.state_at(0, 3, 0);
        let mut count = 0i32;
        for _ in 0..4 {
            let step = m.step(&s, check(0), &mut rng).unwrap();
            count += if step.observation == RockObservation::Good { 1 } else { -1 };
            s = step.state;
        }
        assert_eq!(s.evidence(0), RockEvidence { count: count as i8, measured: 4 });
        assert_eq!(s.evidence(1), RockEvidence { count: 0, measured: 0 });
        // Saturation at +7 / −8 with an always-right check at distance 0.
        let mut s = m.state_at(2, 0, 1); // on rock 0, good
        for _ in 0..10 {
            s = m.step(&s, check(0), &mut rng).unwrap().state;
        }
        assert_eq!(s.evidence(0), RockEvidence { count: 7, measured: 15 });
        let mut s = m.state_at(2, 0, 0);
        for _ in 0..10 {
            s = m.step(&s, check(0), &mut rng).unwrap().state;
        }
        assert_eq!(s.evidence(0), RockEvidence { count: -8, measured: 15 });
    }

    #[test]
    fn mdp_heuristic_on_a_2x2_by_hand() {
        let m = tiny();
        let g: f64 = 0.95;
        // Rock bad: from (0, 1) the best is to exit: east (t = 0) then east off the edge at t = 1.
        assert!((m.heuristic_value(&m.state_at(0, 1, 0)).unwrap().unwrap() - 10.0 * g).abs() < 1e-12);
        // Rock good: south (t0), sample at t1 (+10), east (t2), exit at t3 (+10):
        // 10γ + 10γ³ = 9.5 + 8.57375 = 18.07375, better than exiting at once (9.5).
        let v = m.heuristic_value(&m.state_at(0, 1, 1)).unwrap().unwrap();
        assert!((v - 18.073_75).abs() < 1e-12, "{v}");
        // From (1, 0) with the rock good: west, sample at t1, east, exit at t3: same 18.07375.
        assert!((m.heuristic_value(&m.state_at(1, 0, 1)).unwrap().unwrap() - 18.073_75).abs() < 1e-12);
        // On the rock, good: sample now (+10), east, exit at t2: 10 + 10γ² = 19.025.
        assert!((m.heuristic_value(&m.state_at(0, 0, 1)).unwrap().unwrap() - 19.025).abs() < 1e-12);
        // On the last column without good rocks: exit now.
        assert_eq!(m.heuristic_value(&m.state_at(1, 1, 0)).unwrap(), Some(10.0));
    }

    /// Value iteration on the fully observed MDP through `step` itself (moves and samples are
    /// deterministic; checks do not change the physical state) must agree with the closed form.
    #[test]
    fn mdp_heuristic_matches_value_iteration_through_step() {
        let layout = RockSampleLayout { size: 4, start: (0, 2), rocks: vec![(1, 0), (3, 3), (2, 2)] };
        let m = RockSample::with_layout(RockSampleConfig::new(4, 3), layout).unwrap();
        let mut rng = rng::seeded(0);
        let (n, masks) = (4usize, 8usize);
        let index = |s: &RockSampleState| s.good_mask() as usize * n * n + s.y as usize * n + s.x as usize;
        let mut v = vec![0.0; masks * n * n];
        for _ in 0..500 {
            let mut next = v.clone();
            for mask in 0..masks {
                for y in 0..n as u8 {
                    for x in 0..n as u8 {
                        let s = m.state_at(x, y, mask as u16);
                        let best = (0..SAMPLE + 1)
                            .map(|a| {
                                let st = m.step(&s, a, &mut rng).unwrap();
                                st.reward + if st.terminal { 0.0 } else { 0.95 * v[index(&st.state)] }
                            })
                            .fold(f64::NEG_INFINITY, f64::max);
                        next[index(&s)] = best;
                    }
                }
            }
            v = next;
        }
        let table = m.mdp_values();
        for (i, (a, b)) in v.iter().zip(table).enumerate() {
            assert!((a - b).abs() < 1e-9, "entry {i}: value iteration {a}, closed form {b}");
        }
    }

    #[test]
    fn preferred_actions_follow_silvers_knowledge() {
        let m = rs(7, 8);
        let mut out = Vec::new();
        // Start, no evidence: every rock is interesting; move N/S/E (not W: x = 0), check all.
        let s = m.state_at(0, 3, 0);
        m.preferred_actions(&s, &mut out).unwrap();
        assert_eq!(out, vec![NORTH, SOUTH, EAST, 5, 6, 7, 8, 9, 10, 11, 12]);
        // On rock 1 at (0, 1) after two "good" checks: sample.
        let mut s = m.state_at(0, 1, 0b10);
        s.record_check(1, true, 1.0);
        s.record_check(1, true, 1.0);
        m.preferred_actions(&s, &mut out).unwrap();
        assert_eq!(out, vec![SAMPLE]);
        // All rocks believed bad (negative counts): head east.
        let mut s = m.state_at(3, 3, 0);
        for r in 0..8 {
            s.record_check(r, false, 1.0);
        }
        m.preferred_actions(&s, &mut out).unwrap();
        assert_eq!(out, vec![EAST]);
        // Only rock 6 at (5, 5) left plausible, once said good: move north and east towards it,
        // check only it (the others have count −1 but are still "uncertain": |count| < 2).
        s.evidence[6] = 0;
        s.record_check(6, true, 1.0);
        m.preferred_actions(&s, &mut out).unwrap();
        assert_eq!(out, vec![NORTH, EAST, 5, 6, 7, 8, 9, 10, 11, 12]);
        // Checked at distance 0: never checked again.
        let mut s = m.state_at(2, 0, 1);
        s.record_check(0, false, f32::INFINITY);
        m.preferred_actions(&s, &mut out).unwrap();
        assert!(!out.contains(&check(0)) && !out.contains(&SAMPLE));
    }

    #[test]
    fn local_transform_never_contradicts_a_certain_check() {
        let m = rs(7, 8);
        let mut rng = rng::seeded(4);
        // On rock 0 (2, 0) a check is always right: flipping rock 0 is always refused; flipping
        // another (never checked) rock is accepted.
        let s = m.step(&m.state_at(2, 0, 1), check(0), &mut rng).unwrap().state;
        assert_eq!(s.log_odds(0), f64::INFINITY);
        let (mut refused, mut flipped_others) = (0, 0);
        for _ in 0..1000 {
            match m.local_transform(&s, check(0), &RockObservation::Good, &mut rng).unwrap() {
                None => refused += 1,
                Some(t) => {
                    assert!(t.is_good(0), "a flip contradicting a certain check was accepted");
                    assert_eq!((t.good ^ s.good).count_ones(), 1);
                    flipped_others += 1;
                }
            }
        }
        // Rock 0 is picked with probability 1/8: 125 expected refusals, sd ≈ 10.5.
        assert!((70..180).contains(&refused), "{refused}");
        assert_eq!(refused + flipped_others, 1000);
        // Sampled rocks are never flipped.
        let mut s = m.state_at(2, 0, 1);
        s = m.step(&s, SAMPLE, &mut rng).unwrap().state;
        for _ in 0..200 {
            if let Some(t) = m.local_transform(&s, SAMPLE, &RockObservation::None, &mut rng).unwrap() {
                assert!(!t.is_good(0));
            }
        }
    }

    /// The state after checking `rock` from `(x, y)` with the reading `said` (redrawn until it
    /// says so).
    fn checked(m: &RockSample, s: RockSampleState, (x, y): (u8, u8), rock: usize, said: RockObservation, rng: &mut Rng) -> RockSampleState {
        let from = RockSampleState { x, y, ..s };
        loop {
            let step = m.step(&from, check(rock), rng).unwrap();
            if step.observation == said {
                return step.state;
            }
        }
    }

    #[test]
    fn local_transforms_leave_the_posterior_of_every_check_invariant() {
        let m = rs(7, 8);
        let mut rng = rng::seeded(6);
        // Rock 3 at (6, 3): checked from (2, 6) (d = 5, η₁ = 0.920448) it said good, then from
        // (0, 0) (d = √45, η₂ = 0.896279) bad. Bayes with the prior ½:
        // P(good) = η₁(1 − η₂) / (η₁(1 − η₂) + (1 − η₁)η₂) = 0.572462; the last reading alone
        // would give 1 − η₂ = 0.103721.
        let s = checked(&m, m.state_at(2, 6, 1 << 3), (2, 6), 3, RockObservation::Good, &mut rng);
        let mut s = checked(&m, s, (0, 0), 3, RockObservation::Bad, &mut rng);
        let (mut good, mut unchecked_good, n) = (0usize, 0usize, 400_000);
        for _ in 0..n {
            if let Some(t) = m.local_transform(&s, check(3), &RockObservation::Bad, &mut rng).unwrap() {
                s = t;
            }
            good += usize::from(s.is_good(3));
            unchecked_good += usize::from(s.is_good(0));
        }
        let (p, p0) = (good as f64 / n as f64, unchecked_good as f64 / n as f64);
        // A rock is proposed once in 8 moves; the chain's standard error here is about 0.005.
        assert!((p - 0.572_462).abs() < 0.03, "P(rock 3 good) = {p}");
        // A rock never checked keeps its prior.
        assert!((p0 - 0.5).abs() < 0.03, "P(rock 0 good) = {p0}");
    }

    #[test]
    fn same_seed_same_trajectory_with_random_legal_actions() {
        let m = rs(11, 11);
        let run = |seed| {
            let mut rng = rng::seeded(seed);
            let mut s = m.sample_initial_state(&mut rng).unwrap();
            let mut legal = Vec::new();
            let mut out = Vec::new();
            for _ in 0..300 {
                m.legal_actions(&s, &mut legal).unwrap();
                let a = legal[rng::index(&mut rng, legal.len())];
                let step = m.step(&s, a, &mut rng).unwrap();
                out.push((a, step.observation, step.reward.to_bits()));
                s = if step.terminal { m.sample_initial_state(&mut rng).unwrap() } else { step.state };
            }
            out
        };
        assert_eq!(run(9), run(9));
        assert_ne!(run(9), run(10));
    }

    #[test]
    fn initial_rocks_are_good_half_the_time() {
        let m = rs(7, 8);
        let mut rng = rng::seeded(5);
        let n = 50_000;
        let mut per_rock = [0usize; 8];
        for _ in 0..n {
            let s = m.sample_initial_state(&mut rng).unwrap();
            assert_eq!(s.position(), Some((0, 3)));
            for (r, c) in per_rock.iter_mut().enumerate() {
                *c += usize::from(s.is_good(r));
            }
        }
        // 5 sd of a proportion with p = ½ over 5e4 draws: 0.0112.
        for c in per_rock {
            assert!((c as f64 / n as f64 - 0.5).abs() < 0.0112);
        }
    }
}
