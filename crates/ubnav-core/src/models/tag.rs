//! Tag (Pineau, Gordon & Thrun 2003, "Point-based value iteration"), as implemented by DESPOT
//! (`examples/cpp_models/tag`) and the POMCP-style `tag.cpp` found in POMCP derivatives.
//!
//! A robot chases an opponent on a 29-cell map: a 10×2 corridor (y = 0, 1; x = 0..9) with a 3×3
//! room on top of columns 5–7 (y = 2..4). North is +y.
//!
//! ```text
//! y=4            . . .
//! y=3            . . .
//! y=2            . . .
//! y=1  . . . . . . . . . .
//! y=0  . . . . . . . . . .
//!      0 1 2 3 4 5 6 7 8 9
//! ```
//!
//! Actions, in this order: north, south, east, west, tag. A move costs −1 (into a wall the robot
//! stays, still −1); tag gives +10 and ends the episode when robot and opponent share a cell,
//! −10 otherwise. The opponent then moves *away from the robot's position before the robot's
//! move*: with probability 0.4 along x and 0.4 along y, each time away from the robot, or — when
//! both share that coordinate — either way with 0.2 each; with 0.2 it stays; a move into a wall
//! leaves it in place. (DESPOT's `OppTransitionDistribution` and the POMCP-style `MoveOpponent`,
//! which picks uniformly from a candidate list, give exactly this distribution.) After every
//! action the robot observes its own cell and whether the opponent is in it. γ = 0.95.
//!
//! Initial belief: the opponent uniform over the 29 cells; the robot at
//! [`TagConfig::robot_start`] if given (the robot's position then is known from the start), else
//! uniform as in Pineau's problem and DESPOT's prior — it is observed exactly from the first
//! observation on.

use crate::error::{ModelError, ScenarioError};
use crate::pomdp::{ActionId, Pomdp, Step};
use crate::rng::{self, Rng};

pub const NORTH: ActionId = 0;
pub const SOUTH: ActionId = 1;
pub const EAST: ActionId = 2;
pub const WEST: ActionId = 3;
pub const TAG: ActionId = 4;

/// Number of cells of the map.
pub const NUM_CELLS: usize = 29;

/// Opponent marker after a successful tag (absorbing terminal state).
const TAGGED: u8 = u8::MAX;
/// `last_action` before the first step.
const NO_ACTION: u8 = u8::MAX;

/// Whether `(x, y)` is a cell of the map.
pub fn inside(x: i32, y: i32) -> bool {
    if (0..2).contains(&y) { (0..10).contains(&x) } else { (2..5).contains(&y) && (5..8).contains(&x) }
}

/// The index of cell `(x, y)`: row-major over the corridor (0..20), then the room (20..29).
pub fn cell_index(x: u8, y: u8) -> Option<u8> {
    inside(x as i32, y as i32).then(|| if y < 2 { y * 10 + x } else { 20 + (y - 2) * 3 + (x - 5) })
}

/// The coordinates of cell `index`.
pub fn cell_coords(index: u8) -> (u8, u8) {
    if index < 20 { (index % 10, index / 10) } else { ((index - 20) % 3 + 5, (index - 20) / 3 + 2) }
}

/// The parameters of Tag. [`Default`] gives the constants of Pineau et al. (2003).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagConfig {
    /// Reward of each move (standard −1).
    pub move_reward: f64,
    /// Reward of tagging the opponent (standard +10; ends the episode).
    pub tag_reward: f64,
    /// Reward of tagging an empty cell (standard −10).
    pub failed_tag_reward: f64,
    /// Probability that the opponent tries to move away (standard 0.8).
    pub opponent_move_probability: f64,
    /// Discount factor γ (standard 0.95).
    pub discount: f64,
    /// The robot's start cell, or `None` for a uniformly random start (standard).
    pub robot_start: Option<(u8, u8)>,
}

impl Default for TagConfig {
    fn default() -> Self {
        Self {
            move_reward: -1.0,
            tag_reward: 10.0,
            failed_tag_reward: -10.0,
            opponent_move_probability: 0.8,
            discount: 0.95,
            robot_start: None,
        }
    }
}

/// A Tag state: robot cell, opponent cell and the previous action (for the "don't double back"
/// knowledge; it is part of the history every particle shares).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TagState {
    robot: u8,
    opponent: u8,
    last_action: u8,
}

impl TagState {
    pub fn robot(&self) -> (u8, u8) {
        cell_coords(self.robot)
    }

    /// The opponent's cell, or `None` once it has been tagged.
    pub fn opponent(&self) -> Option<(u8, u8)> {
        (self.opponent != TAGGED).then(|| cell_coords(self.opponent))
    }

    pub fn tagged(&self) -> bool {
        self.opponent == TAGGED
    }

    pub fn last_action(&self) -> Option<ActionId> {
        (self.last_action != NO_ACTION).then_some(self.last_action as ActionId)
    }
}

/// What the robot perceives: its own cell and whether the opponent shares it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TagObservation {
    pub robot: u8,
    pub with_opponent: bool,
}

/// The Tag POMDP.
#[derive(Debug, Clone)]
pub struct Tag {
    config: TagConfig,
    /// `neighbour[cell][dir]`: the cell reached by moving in `dir` (the cell itself at a wall).
    neighbour: [[u8; 4]; NUM_CELLS],
    /// The fully observed MDP's optimal values at `robot · 29 + opponent`.
    mdp_values: Vec<f64>,
}

impl Default for Tag {
    fn default() -> Self {
        Self::new(TagConfig::default()).expect("the default Tag config is valid")
    }
}

impl Tag {
    pub fn new(config: TagConfig) -> Result<Self, ScenarioError> {
        let bad = |field: &str, problem: &str| Err(ScenarioError::new("tag config", field, problem));
        if !(0.0..=1.0).contains(&config.opponent_move_probability) {
            return bad("opponent_move_probability", "must be a probability in [0, 1]");
        }
        if !(config.discount > 0.0 && config.discount < 1.0) {
            return bad("discount", "must be in (0, 1)");
        }
        if ![config.move_reward, config.tag_reward, config.failed_tag_reward].iter().all(|r| r.is_finite()) {
            return bad("rewards", "must be finite");
        }
        if config.robot_start.is_some_and(|(x, y)| cell_index(x, y).is_none()) {
            return bad("robot_start", "is not a cell of the map");
        }
        let mut neighbour = [[0u8; 4]; NUM_CELLS];
        for (c, row) in neighbour.iter_mut().enumerate() {
            let (x, y) = cell_coords(c as u8);
            for (dir, (dx, dy)) in [(0, 1), (0, -1), (1, 0), (-1, 0)].into_iter().enumerate() {
                let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                row[dir] = if inside(nx, ny) { cell_index(nx as u8, ny as u8).unwrap() } else { c as u8 };
            }
        }
        let mut tag = Self { config, neighbour, mdp_values: Vec::new() };
        tag.mdp_values = tag.value_iteration();
        Ok(tag)
    }

    pub fn config(&self) -> &TagConfig {
        &self.config
    }

    /// The state with the robot and opponent at the given cells, before any action.
    pub fn state_at(&self, robot: (u8, u8), opponent: (u8, u8)) -> Option<TagState> {
        Some(TagState {
            robot: cell_index(robot.0, robot.1)?,
            opponent: cell_index(opponent.0, opponent.1)?,
            last_action: NO_ACTION,
        })
    }

    /// Where the opponent goes from `opponent` when the robot is at `robot`: up to five
    /// `(cell, probability)` pairs, one per outcome (cells may repeat when walls block moves).
    pub fn opponent_distribution(&self, robot: u8, opponent: u8) -> [(u8, f64); 5] {
        let p = self.config.opponent_move_probability;
        let (rx, ry) = cell_coords(robot);
        let (ox, oy) = cell_coords(opponent);
        let n = &self.neighbour[opponent as usize];
        let axis = |away_pos: bool, aligned: bool, pos: usize, neg: usize| {
            if aligned { [(n[pos], p / 4.0), (n[neg], p / 4.0)] } else { [(n[if away_pos { pos } else { neg }], p / 2.0), (opponent, 0.0)] }
        };
        let [a, b] = axis(ox > rx, ox == rx, EAST, WEST);
        let [c, d] = axis(oy > ry, oy == ry, NORTH, SOUTH);
        [a, b, c, d, (opponent, 1.0 - p)]
    }

    /// One opponent move with a single uniform draw, matching [`Tag::opponent_distribution`].
    #[inline]
    fn move_opponent(&self, robot: u8, opponent: u8, rng: &mut Rng) -> u8 {
        let p = self.config.opponent_move_probability;
        let u = rng::uniform(rng);
        if u >= p {
            return opponent;
        }
        let (rx, ry) = cell_coords(robot);
        let (ox, oy) = cell_coords(opponent);
        let n = &self.neighbour[opponent as usize];
        // u < p/2: along x; p/2 ≤ u < p: along y. When aligned, the lower half of that range
        // goes the positive way.
        let (o, r, base, pos, neg) = if u < 0.5 * p { (ox, rx, 0.0, EAST, WEST) } else { (oy, ry, 0.5 * p, NORTH, SOUTH) };
        let dir = if o == r {
            if u - base < 0.25 * p { pos } else { neg }
        } else if o > r {
            pos
        } else {
            neg
        };
        n[dir]
    }

    fn value_iteration(&self) -> Vec<f64> {
        let c = &self.config;
        let gamma = c.discount;
        let mut v = vec![0.0; NUM_CELLS * NUM_CELLS];
        loop {
            let mut delta: f64 = 0.0;
            for r in 0..NUM_CELLS as u8 {
                for o in 0..NUM_CELLS as u8 {
                    let dist = self.opponent_distribution(r, o);
                    let expect = |robot: u8| dist.iter().map(|&(o2, p)| p * v[robot as usize * NUM_CELLS + o2 as usize]).sum::<f64>();
                    let moves = (0..4).map(|a| c.move_reward + gamma * expect(self.neighbour[r as usize][a])).fold(f64::NEG_INFINITY, f64::max);
                    // Tagging the opponent ends the episode; a failed tag lets it move.
                    let tag = if r == o { c.tag_reward } else { c.failed_tag_reward + gamma * expect(r) };
                    let best = moves.max(tag);
                    let i = r as usize * NUM_CELLS + o as usize;
                    delta = delta.max((best - v[i]).abs());
                    v[i] = best;
                }
            }
            if delta < 1e-12 {
                return v;
            }
        }
    }

    fn observe(state: &TagState) -> TagObservation {
        TagObservation { robot: state.robot, with_opponent: state.robot == state.opponent }
    }
}

impl Pomdp for Tag {
    type State = TagState;
    type Observation = TagObservation;

    fn num_actions(&self) -> usize {
        5
    }

    fn action_name(&self, action: ActionId) -> String {
        ["north", "south", "east", "west", "tag"].get(action).map_or_else(|| format!("a{action}"), |s| (*s).into())
    }

    fn discount(&self) -> f64 {
        self.config.discount
    }

    fn reward_range(&self) -> (f64, f64) {
        let c = &self.config;
        let r = [c.move_reward, c.tag_reward, c.failed_tag_reward];
        (r.iter().copied().fold(f64::INFINITY, f64::min), r.iter().copied().fold(f64::NEG_INFINITY, f64::max))
    }

    fn sample_initial_state(&self, rng: &mut Rng) -> Result<TagState, ModelError> {
        let robot = match self.config.robot_start {
            Some((x, y)) => cell_index(x, y).expect("validated at construction"),
            None => rng::index(rng, NUM_CELLS) as u8,
        };
        let opponent = rng::index(rng, NUM_CELLS) as u8;
        Ok(TagState { robot, opponent, last_action: NO_ACTION })
    }

    #[inline]
    fn step(&self, state: &TagState, action: ActionId, rng: &mut Rng) -> Result<Step<TagState, TagObservation>, ModelError> {
        if action >= 5 {
            return Err(ModelError::InvalidAction { action, num_actions: 5 });
        }
        let mut s = *state;
        s.last_action = action as u8;
        if s.tagged() {
            return Ok(Step { state: s, observation: Self::observe(&s), reward: 0.0, terminal: true });
        }
        let reward = if action == TAG {
            if s.robot == s.opponent {
                s.opponent = TAGGED;
                return Ok(Step { state: s, observation: Self::observe(&s), reward: self.config.tag_reward, terminal: true });
            }
            self.config.failed_tag_reward
        } else {
            self.config.move_reward
        };
        s.opponent = self.move_opponent(s.robot, s.opponent, rng);
        if action < TAG {
            s.robot = self.neighbour[s.robot as usize][action];
        }
        Ok(Step { state: s, observation: Self::observe(&s), reward, terminal: false })
    }

    /// The standard Tag knowledge (DESPOT's POMCP prior and rollout policy for Tag, and the
    /// POMCP-style `GeneratePreferred`): before any observation, none; if the last observation
    /// put the opponent in the robot's cell, tag; otherwise move, but not into a wall and not
    /// back the way the robot came. Never a tag that is sure to fail.
    fn preferred_actions(&self, state: &TagState, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        out.clear();
        let Some(last) = state.last_action() else { return Ok(()) };
        if state.tagged() {
            return Ok(());
        }
        if state.robot == state.opponent {
            out.push(TAG);
            return Ok(());
        }
        let opposite = [SOUTH, NORTH, WEST, EAST];
        let n = &self.neighbour[state.robot as usize];
        out.extend((0..4).filter(|&d| n[d] != state.robot && (last >= TAG || opposite[last] != d)));
        if out.is_empty() {
            out.extend((0..4).filter(|&d| n[d] != state.robot));
        }
        Ok(())
    }

    /// The optimal value of the fully observed MDP (robot and opponent both seen), computed by
    /// value iteration over the 29 × 29 states at construction.
    fn heuristic_value(&self, state: &TagState) -> Result<Option<f64>, ModelError> {
        if state.tagged() {
            return Ok(Some(0.0));
        }
        Ok(Some(self.mdp_values[state.robot as usize * NUM_CELLS + state.opponent as usize]))
    }

    /// Move the opponent by one cell (or keep it) so that it stays consistent with the last
    /// observation: the robot is put in the observed cell, and a "not with the opponent"
    /// observation forbids the robot's cell. After a "with the opponent" observation the state is
    /// pinned down and there is no other consistent state (`None`). (The POMCP-style `LocalMove`
    /// redraws the opponent uniformly over the map and rejects inconsistent draws; a one-cell move
    /// keeps the particle where the belief has mass.)
    fn local_transform(
        &self,
        state: &TagState,
        action: ActionId,
        observation: &TagObservation,
        rng: &mut Rng,
    ) -> Result<Option<TagState>, ModelError> {
        self.check_action(action)?;
        if state.tagged() || observation.with_opponent || observation.robot as usize >= NUM_CELLS {
            return Ok(None);
        }
        let mut s = *state;
        s.robot = observation.robot;
        let dir = rng::index(rng, 4);
        s.opponent = self.neighbour[s.opponent as usize][dir];
        if s.opponent == s.robot || s == *state {
            return Ok(None);
        }
        Ok(Some(s))
    }

    fn observation_probability(&self, next_state: &TagState, action: ActionId, observation: &TagObservation) -> Result<Option<f64>, ModelError> {
        self.check_action(action)?;
        Ok(Some(if Self::observe(next_state) == *observation { 1.0 } else { 0.0 }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn outcome_frequencies(tag: &Tag, s: TagState, action: ActionId, n: usize, seed: u64) -> HashMap<(u8, u8), f64> {
        let mut rng = rng::seeded(seed);
        let mut counts = HashMap::new();
        for _ in 0..n {
            let step = tag.step(&s, action, &mut rng).unwrap();
            *counts.entry(step.state.opponent().unwrap()).or_insert(0.0) += 1.0 / n as f64;
        }
        counts
    }

    #[test]
    fn the_map_has_29_cells_shaped_as_published() {
        let cells: Vec<(i32, i32)> = (0..5).flat_map(|y| (0..10).map(move |x| (x, y))).filter(|&(x, y)| inside(x, y)).collect();
        assert_eq!(cells.len(), 29);
        for (x, y) in [(0, 0), (9, 1), (5, 2), (7, 2), (6, 4), (5, 4), (7, 4)] {
            assert!(inside(x, y), "({x}, {y}) should be a cell");
        }
        for (x, y) in [(4, 2), (8, 2), (0, 2), (9, 4), (6, 5), (-1, 0), (10, 1)] {
            assert!(!inside(x, y), "({x}, {y}) should be a wall");
        }
        for i in 0..29u8 {
            let (x, y) = cell_coords(i);
            assert_eq!(cell_index(x, y), Some(i));
        }
    }

    #[test]
    fn opponent_moves_away_with_the_published_probabilities() {
        let tag = Tag::default();
        let n = 200_000;
        // 5 sd of a proportion near 0.4 over 2e5 draws: 0.0055.
        let tol = 0.0055;
        // Robot (0, 0), opponent (3, 0), same row: east (away) 0.4; north 0.2; south is a wall,
        // so it stays: 0.2 + 0.2. A failed tag keeps the robot in place.
        let s = tag.state_at((0, 0), (3, 0)).unwrap();
        let f = outcome_frequencies(&tag, s, TAG, n, 1);
        assert_eq!(f.len(), 3);
        assert!((f[&(4, 0)] - 0.4).abs() < tol);
        assert!((f[&(3, 1)] - 0.2).abs() < tol);
        assert!((f[&(3, 0)] - 0.4).abs() < tol);
        // Robot (6, 2), opponent (6, 4), same column, opponent north of the robot: north (away)
        // is a wall (0.4 stays), east 0.2, west 0.2, plus 0.2 stay.
        let s = tag.state_at((6, 2), (6, 4)).unwrap();
        let f = outcome_frequencies(&tag, s, TAG, n, 2);
        assert!((f[&(6, 4)] - 0.6).abs() < tol);
        assert!((f[&(7, 4)] - 0.2).abs() < tol);
        assert!((f[&(5, 4)] - 0.2).abs() < tol);
        // Diagonal: robot (2, 0), opponent (5, 1): east 0.4 to (6, 1), north 0.4 to (5, 2).
        // The opponent flees from where the robot *was*: moving the robot does not change this.
        let s = tag.state_at((2, 0), (5, 1)).unwrap();
        let f = outcome_frequencies(&tag, s, NORTH, n, 3);
        assert!((f[&(6, 1)] - 0.4).abs() < tol);
        assert!((f[&(5, 2)] - 0.4).abs() < tol);
        assert!((f[&(5, 1)] - 0.2).abs() < tol);
        // The exact distribution agrees and sums to one.
        let d = tag.opponent_distribution(cell_index(2, 0).unwrap(), cell_index(5, 1).unwrap());
        assert!((d.iter().map(|x| x.1).sum::<f64>() - 1.0).abs() < 1e-15);
        let to = |c: (u8, u8)| d.iter().filter(|x| x.0 == cell_index(c.0, c.1).unwrap()).map(|x| x.1).sum::<f64>();
        assert!((to((6, 1)) - 0.4).abs() < 1e-15 && (to((5, 2)) - 0.4).abs() < 1e-15 && (to((5, 1)) - 0.2).abs() < 1e-15);
    }

    #[test]
    fn rewards_tagging_and_walls() {
        let tag = Tag::default();
        let mut rng = rng::seeded(4);
        // Co-located: tag succeeds, +10, terminal.
        let s = tag.state_at((6, 3), (6, 3)).unwrap();
        let step = tag.step(&s, TAG, &mut rng).unwrap();
        assert_eq!((step.reward, step.terminal), (10.0, true));
        assert!(step.state.tagged());
        assert_eq!(tag.heuristic_value(&step.state).unwrap(), Some(0.0));
        // Not co-located: −10, not terminal, robot stays.
        let s = tag.state_at((0, 0), (9, 1)).unwrap();
        let step = tag.step(&s, TAG, &mut rng).unwrap();
        assert_eq!((step.reward, step.terminal, step.state.robot()), (-10.0, false, (0, 0)));
        // Moves cost −1; into a wall the robot stays.
        let step = tag.step(&s, WEST, &mut rng).unwrap();
        assert_eq!((step.reward, step.state.robot()), (-1.0, (0, 0)));
        let step = tag.step(&s, NORTH, &mut rng).unwrap();
        assert_eq!((step.reward, step.state.robot()), (-1.0, (0, 1)));
        let s = tag.state_at((4, 1), (0, 0)).unwrap();
        assert_eq!(tag.step(&s, NORTH, &mut rng).unwrap().state.robot(), (4, 1));
        let s = tag.state_at((5, 1), (0, 0)).unwrap();
        assert_eq!(tag.step(&s, NORTH, &mut rng).unwrap().state.robot(), (5, 2));
        assert_eq!(tag.reward_range(), (-10.0, 10.0));
        assert!(tag.step(&s, 5, &mut rng).is_err());
    }

    #[test]
    fn observations_report_the_robot_and_co_location() {
        let tag = Tag::default();
        let mut rng = rng::seeded(5);
        // Robot (0, 0) moves east onto (1, 0) where the opponent was; the opponent at (1, 0)
        // flees from (0, 0): east 0.4, north 0.2, south (wall) 0.2 stays, 0.2 stays. So the robot
        // lands on it with probability 0.4.
        let s = tag.state_at((0, 0), (1, 0)).unwrap();
        let n = 100_000;
        let mut together = 0;
        for _ in 0..n {
            let step = tag.step(&s, EAST, &mut rng).unwrap();
            assert_eq!(step.observation.robot, cell_index(1, 0).unwrap());
            assert_eq!(step.observation.with_opponent, step.state.opponent() == Some((1, 0)));
            assert_eq!(tag.observation_probability(&step.state, EAST, &step.observation).unwrap(), Some(1.0));
            let wrong = TagObservation { with_opponent: !step.observation.with_opponent, ..step.observation };
            assert_eq!(tag.observation_probability(&step.state, EAST, &wrong).unwrap(), Some(0.0));
            together += usize::from(step.observation.with_opponent);
        }
        // 5 sd: 5·sqrt(0.24/1e5) = 0.0077.
        assert!((together as f64 / n as f64 - 0.4).abs() < 0.0077);
    }

    #[test]
    fn mdp_heuristic_is_consistent_with_the_dynamics() {
        let tag = Tag::default();
        let mut rng = rng::seeded(6);
        let v = |s: &TagState| tag.heuristic_value(s).unwrap().unwrap();
        // Co-located: tag at once, worth exactly 10.
        assert_eq!(v(&tag.state_at((3, 1), (3, 1)).unwrap()), 10.0);
        // Bellman equation estimated through `step`: V(s) = max_a E[r + γ V(s')]. 40 000 draws of
        // a quantity within [−10 − 20, 10]: standard error below 0.1; tolerance 0.25.
        for (robot, opp) in [((0, 0), (9, 1)), ((6, 4), (6, 2)), ((4, 0), (5, 0))] {
            let s = tag.state_at(robot, opp).unwrap();
            let q = |a| {
                let n = 40_000;
                (0..n)
                    .map(|_| {
                        let st = tag.step(&s, a, &mut rng).unwrap();
                        st.reward + if st.terminal { 0.0 } else { 0.95 * v(&st.state) }
                    })
                    .sum::<f64>()
                    / n as f64
            };
            let best = (0..5).map(q).fold(f64::NEG_INFINITY, f64::max);
            assert!((best - v(&s)).abs() < 0.25, "{robot:?} {opp:?}: sampled {best}, table {}", v(&s));
            // Values are bounded by tagging at the earliest possible moment.
            assert!(v(&s) < 10.0 && v(&s) > -20.0);
        }
    }

    #[test]
    fn preferred_actions_tag_when_together_and_never_double_back() {
        let tag = Tag::default();
        let mut out = Vec::new();
        let mut s = tag.state_at((0, 1), (9, 0)).unwrap();
        tag.preferred_actions(&s, &mut out).unwrap();
        assert!(out.is_empty(), "no knowledge before the first observation");
        s.last_action = EAST as u8;
        tag.preferred_actions(&s, &mut out).unwrap();
        // At (0, 1): north is a wall, west is a wall, west is also doubling back.
        assert_eq!(out, vec![SOUTH, EAST]);
        s.last_action = NORTH as u8;
        tag.preferred_actions(&s, &mut out).unwrap();
        assert_eq!(out, vec![EAST]);
        let mut s = tag.state_at((6, 3), (6, 3)).unwrap();
        s.last_action = WEST as u8;
        tag.preferred_actions(&s, &mut out).unwrap();
        assert_eq!(out, vec![TAG]);
    }

    #[test]
    fn local_transform_stays_consistent_with_the_observation() {
        let tag = Tag::default();
        let mut rng = rng::seeded(7);
        let s = tag.state_at((5, 1), (5, 2)).unwrap();
        let obs = TagObservation { robot: s.robot, with_opponent: false };
        let mut moved = 0;
        for _ in 0..1000 {
            if let Some(t) = tag.local_transform(&s, NORTH, &obs, &mut rng).unwrap() {
                assert_eq!(tag.observation_probability(&t, NORTH, &obs).unwrap(), Some(1.0));
                let (a, b) = (t.opponent().unwrap(), s.opponent().unwrap());
                assert_eq!(a.0.abs_diff(b.0) + a.1.abs_diff(b.1), 1);
                moved += 1;
            }
        }
        // From (5, 2): north (5, 3) and east (6, 2) are fine, south is the robot's cell and west
        // is a wall: half the proposals are accepted (sd ≈ 16).
        assert!((420..580).contains(&moved), "{moved}");
        let together = TagObservation { robot: s.robot, with_opponent: true };
        assert_eq!(tag.local_transform(&s, NORTH, &together, &mut rng).unwrap(), None);
    }

    #[test]
    fn same_seed_same_trajectory() {
        let tag = Tag::default();
        let run = |seed| {
            let mut rng = rng::seeded(seed);
            let mut s = tag.sample_initial_state(&mut rng).unwrap();
            let mut out = Vec::new();
            for _ in 0..300 {
                let a = rng::index(&mut rng, 5);
                let step = tag.step(&s, a, &mut rng).unwrap();
                out.push((step.state, step.observation, step.reward.to_bits()));
                s = if step.terminal { tag.sample_initial_state(&mut rng).unwrap() } else { step.state };
            }
            out
        };
        assert_eq!(run(8), run(8));
        assert_ne!(run(8), run(9));
    }

    #[test]
    fn config_validation_and_known_start() {
        assert!(Tag::new(TagConfig { robot_start: Some((0, 3)), ..TagConfig::default() }).is_err());
        assert!(Tag::new(TagConfig { opponent_move_probability: 1.5, ..TagConfig::default() }).is_err());
        let tag = Tag::new(TagConfig { robot_start: Some((6, 4)), ..TagConfig::default() }).unwrap();
        let mut rng = rng::seeded(10);
        let mut opp = [0usize; NUM_CELLS];
        for _ in 0..29_000 {
            let s = tag.sample_initial_state(&mut rng).unwrap();
            assert_eq!(s.robot(), (6, 4));
            opp[cell_index(s.opponent().unwrap().0, s.opponent().unwrap().1).unwrap() as usize] += 1;
        }
        // Uniform opponent: 1000 expected per cell, sd ≈ 31; 5 sd.
        assert!(opp.iter().all(|&c| (845..1155).contains(&c)), "{opp:?}");
    }
}
