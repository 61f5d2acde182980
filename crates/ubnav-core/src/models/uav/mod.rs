//! The UAV navigation and target-finding POMDP (paper Section 4).
//!
//! - [`state`]: the state variables of Section 4.2.
//! - [`dynamics`]: the transition of Section 4.4 — Equations (2)–(3) integrated over the
//!   controllers' characteristic step responses (Figure 2), with the heading deviation σ_a.
//! - [`sensing`]: the observation model of Section 4.5 — odometry and AR-tag position fixes,
//!   and the downward camera's footprint.
//! - [`odometry`]: the dead reckoning's drifting error as part of the state
//!   (`planner.odometry_model = "drift"`), reset by AR-tag fixes.
//! - [`changes`]: obstacles, tags and the target prior changing mid-mission, for ABT.
//! - [`geodesic`]: the route length to the target around obstacles, which guides the
//!   preferred actions and the heuristic value.
//! - `airspace`: the region and its obstacles, indexed so that flights in open space skip their
//!   tests.
//! - this module: the model itself (rewards of Table 2, the initial belief of Equation (1)).

mod airspace;
pub mod changes;
pub mod dynamics;
pub mod geodesic;
pub mod odometry;
pub mod sensing;
pub mod state;

use std::sync::{Arc, OnceLock};

use serde::Serialize;

pub use changes::UavChange;
pub use dynamics::{Command, Event};
pub use sensing::{Footprint, UavObservation};
pub use state::{Odometry, UavState};

use crate::belief::ParticleBelief;
use crate::error::{ModelError, ScenarioError};
use crate::geometry::{Aabb, Vec3};
use crate::pomdp::{ActionId, Pomdp, Step};
use crate::rng::{self, Rng};
use crate::scenario::{Rewards, Scenario, Terminal};

use airspace::Airspace;

/// The paper's navigation and target-finding problem for one scenario and one believed target
/// location. Built once from a validated [`Scenario`]; all angles inside are radians.
#[derive(Debug, Clone)]
pub struct UavModel {
    name: String,
    airspace: Airspace,
    collision_radius: f64,
    action_names: Vec<String>,
    dynamics: dynamics::Dynamics,
    sensing: sensing::Sensing,
    /// The drift of the dead reckoning; `None` under the paper's independent-error model.
    drift: Option<odometry::Drift>,
    start: Vec3,
    start_sd: Vec3,
    heading: f64,
    heading_sd: f64,
    target_mean: Vec3,
    target_sd: Vec3,
    rewards: Rewards,
    terminal: Terminal,
    /// The scenario as it is now (changes included), which the model is rebuilt from.
    scenario: Scenario,
    /// What the last change did, for [`changes`]' exact tests.
    change: Option<changes::Context>,
    /// The geodesic guide, built on first use (a simulated world never needs it).
    guide: OnceLock<Arc<geodesic::Geodesic>>,
}

/// Tries before the initial-belief sampler gives up on finding a collision-free state.
const MAX_INITIAL_TRIES: usize = 1000;

impl UavModel {
    /// The model for the scenario's target location number `target` (index into
    /// `target.locations`).
    pub fn new(scenario: &Scenario, target: usize) -> Result<Self, ScenarioError> {
        let locations = &scenario.target.locations;
        let mean = *locations.get(target).ok_or_else(|| {
            ScenarioError::new(&scenario.scenario.name, "target.locations", format!("has {} locations; there is no number {target}", locations.len()))
        })?;
        Self::with_target(scenario, mean)
    }

    /// The model with the target prior centred on `target_mean`, which must be a place the
    /// target can be, as a scenario's `target.locations` must (in the region, not inside an
    /// obstacle).
    pub fn with_target(scenario: &Scenario, target_mean: Vec3) -> Result<Self, ScenarioError> {
        crate::scenario::target_location(scenario, "target", &target_mean).map_err(|(field, problem)| ScenarioError::new(&scenario.scenario.name, field, problem))?;
        Self::centred_on(scenario, target_mean)
    }

    /// [`with_target`](Self::with_target) for a prior mean that need only lie in the region: a
    /// change may later put an obstacle over the mean of a prior with some spread.
    pub(crate) fn centred_on(scenario: &Scenario, target_mean: Vec3) -> Result<Self, ScenarioError> {
        if !target_mean.iter().all(|v| v.is_finite()) || !scenario.region.contains(target_mean) {
            return Err(ScenarioError::new(&scenario.scenario.name, "target", format!("{target_mean:?} is not a finite point inside the flying region")));
        }
        let obstacles: Vec<Aabb> = scenario.obstacles.iter().map(|o| o.aabb()).collect();
        let dynamics = dynamics::Dynamics::new(scenario);
        let sensing = sensing::Sensing::new(scenario, &obstacles);
        // Cells of half an action's longest flight, about the size of the boxes flights are
        // tested in.
        let airspace = Airspace::new(scenario.region, obstacles, 0.5 * dynamics.max_horizontal_step());
        Ok(Self {
            name: scenario.scenario.name.clone(),
            collision_radius: scenario.uav.collision_radius,
            action_names: scenario.actions.list.iter().map(|a| a.name.clone()).collect(),
            dynamics,
            sensing,
            drift: odometry::Drift::new(scenario),
            airspace,
            start: scenario.uav.start,
            start_sd: scenario.uav.start_sd,
            heading: scenario.uav.heading_deg.to_radians(),
            heading_sd: scenario.uav.heading_sd_deg.to_radians(),
            target_mean,
            target_sd: scenario.target.sd,
            rewards: scenario.rewards.clone(),
            terminal: scenario.terminal.clone(),
            scenario: scenario.clone(),
            change: None,
            guide: OnceLock::new(),
        })
    }

    /// The planner's model: the UAV grown by `planner.safety_margin`.
    pub fn for_planning(scenario: &Scenario, target_mean: Vec3) -> Result<Self, ScenarioError> {
        let mut model = Self::with_target(scenario, target_mean)?;
        model.collision_radius += scenario.planner.safety_margin;
        model.geodesic();
        Ok(model)
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// The scenario the model was built from, with the changes applied so far.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    pub fn region(&self) -> &Aabb {
        self.airspace.region()
    }

    pub fn target_mean(&self) -> Vec3 {
        self.target_mean
    }

    /// The motion command of an action, angles in radians.
    pub fn command(&self, action: ActionId) -> &Command {
        self.dynamics.command(action)
    }

    /// The radius within which the model counts a collision (the UAV's, plus the planner's
    /// safety margin for a planning model).
    pub fn collision_radius(&self) -> f64 {
        self.collision_radius
    }

    /// Whether a UAV centred at `p` touches an obstacle (its collision sphere overlaps a box).
    pub fn collides(&self, p: Vec3) -> bool {
        let r2 = self.collision_radius * self.collision_radius;
        self.airspace.obstacles().iter().any(|o| o.distance_squared(p) < r2)
    }

    /// The distance field to the target prior's mean for the model's collision sphere, built
    /// the first time it is asked for.
    pub fn geodesic(&self) -> &geodesic::Geodesic {
        self.guide.get_or_init(|| Arc::new(self.field(geodesic::COMFORT)))
    }

    /// A distance field to the target prior's mean for the model's collision sphere, keeping
    /// `comfort` (m) beyond it off the walls where it can.
    fn field(&self, comfort: f64) -> geodesic::Geodesic {
        geodesic::Geodesic::new(self.airspace.region(), self.airspace.obstacles(), self.collision_radius, self.target_mean, self.dynamics.climb_time_ratio(), comfort)
    }

    /// Whether the guide has been built (a model rebuilt by a change builds it again if so).
    pub(crate) fn has_geodesic(&self) -> bool {
        self.guide.get().is_some()
    }

    /// The guide's value at `p` where the straight line is not the way (`None` where it is: the
    /// field's route is straight within its overestimate of a straight route, ~8% and two
    /// cells, and its crowding cost near walls, and the level line to the prior's mean clears
    /// every obstacle by the collision radius; there each state's own target guides). `None`
    /// too where no route leads from `p`.
    #[inline]
    fn detour(&self, p: Vec3) -> Option<f64> {
        let along = self.geodesic().distance(p);
        let (dx, dy) = (self.target_mean[0] - p[0], self.target_mean[1] - p[1]);
        let straight = ((dx * dx + dy * dy).sqrt() - self.collision_radius).max(0.0);
        let straight_way = along <= f64::from(geodesic::CROWDING_COST) * (1.1 * straight + 2.0 * geodesic::CELL) && self.level_line_clear(p, self.target_mean);
        (along.is_finite() && !straight_way).then_some(along)
    }

    /// Whether the level line from `p` to above `to` clears every obstacle by the collision
    /// radius.
    fn level_line_clear(&self, p: Vec3, to: Vec3) -> bool {
        let towards = [to[0], to[1], p[2]];
        !self.airspace.obstacles().iter().any(|o| o.inflated(self.collision_radius).segment_crosses_interior(p, towards))
    }

    pub fn in_region(&self, p: Vec3) -> bool {
        self.airspace.region().contains(p)
    }

    /// The noiseless part of the transition: fly `action` from `state` with heading deviation
    /// `deviation` (radians), stopping at the first collision or exit.
    pub fn fly(&self, state: &UavState, action: ActionId, deviation: f64) -> (UavState, Event) {
        let (next, event, _) = self.dynamics.fly(state, action, deviation, &self.airspace, self.collision_radius);
        (next, event)
    }

    /// The noiseless flight of `action` with nothing in the way (no obstacles, no walls): what
    /// the vehicle's controllers will do, for predicting the pose at the action's end.
    pub fn fly_unobstructed(&self, state: &UavState, action: ActionId) -> UavState {
        self.dynamics.fly(state, action, 0.0, &Airspace::unbounded(), self.collision_radius).0
    }

    /// The downward camera's footprint (on the floor, or on the target's plane with
    /// `footprint_height = "above_target"`).
    pub fn footprint(&self, state: &UavState) -> Footprint {
        self.sensing.footprint(state, state.heading.sin_cos())
    }

    /// The target's cell `[column, row]` in the downward image, when it is in view.
    pub fn target_image_cell(&self, state: &UavState) -> Option<[u16; 2]> {
        self.sensing.target_image_cell(state, state.heading.sin_cos(), self.airspace.obstacles())
    }

    /// The downward image's cell of a detection at camera angles `[angle_x, angle_y]` (rad from
    /// the image centre, towards the body's right and back); `None` outside the image.
    pub fn image_cell_of_angles(&self, angles: [f64; 2]) -> Option<[u16; 2]> {
        self.sensing.image_cell_of_angles(angles)
    }

    /// The camera angles of the centre of image cell `[column, row]`; an error for a cell
    /// outside the image grid (its angles would point outside the image).
    pub fn image_cell_angles(&self, cell: [u16; 2]) -> Result<[f64; 2], String> {
        let [columns, rows] = self.sensing.image_cells();
        if u32::from(cell[0]) >= columns || u32::from(cell[1]) >= rows {
            return Err(format!("cell {cell:?} is outside the {columns} × {rows} image grid (columns 0 to {}, rows 0 to {})", columns - 1, rows - 1));
        }
        Ok(self.sensing.image_cell_angles(cell))
    }

    /// The world position of the centre of AR tag `id`.
    pub fn tag_center(&self, id: u32) -> Option<Vec3> {
        self.sensing.tag_center(id)
    }

    /// The id of the nearest AR tag the front camera reads from `state`.
    pub fn visible_tag(&self, state: &UavState) -> Option<u32> {
        self.sensing.visible_tag(state, state.heading.sin_cos(), self.airspace.obstacles()).map(|i| self.sensing.tag_id(i))
    }

    /// The reward and whether the episode ends, for reaching `next` with `event` on the way.
    pub fn outcome(&self, next: &UavState, event: Event) -> (f64, bool) {
        self.outcome_of(event, event == Event::None && self.target_image_cell(next).is_some())
    }

    /// Whether the flight of `action` from `state` may have the target in view before its end,
    /// when a detection ends the episode (as the mission runtime ends a mission at the first
    /// control tick with the target in view): the target then lies within the flight's path
    /// length plus the footprint's reach at its highest of the start. Settles most steps
    /// without flying the action interval by interval.
    #[inline]
    fn may_sight_during(&self, state: &UavState, action: ActionId) -> bool {
        if !self.terminal.detection {
            return false;
        }
        let (path, z_hi) = self.dynamics.reach(state, action);
        let within = path + self.sensing.footprint_reach(self.sensing.camera_height(state) + z_hi - state.position[2]);
        let (dx, dy) = (state.target[0] - state.position[0], state.target[1] - state.position[1]);
        dx * dx + dy * dy <= within * within
    }

    /// The reward and whether the episode ends, given whether the target is in view at the end.
    fn outcome_of(&self, event: Event, target_in_view: bool) -> (f64, bool) {
        match event {
            Event::Collision => (self.rewards.collision, self.terminal.collision),
            Event::OutOfRegion => (self.rewards.out_of_region, self.terminal.out_of_region),
            Event::None if target_in_view => (self.rewards.detection, self.terminal.detection),
            Event::None => (self.rewards.move_cost, false),
        }
    }

    /// The noiseless observation of a position estimate: its cell and the tag readable from it
    /// (no target part).
    pub fn observation_of_estimate(&self, estimate: &UavState) -> UavObservation {
        let trig = estimate.heading.sin_cos();
        let tag = self.sensing.visible_tag(estimate, trig, self.airspace.obstacles()).map(|i| self.sensing.tag_id(i));
        UavObservation { cell: self.sensing.cell_of(estimate.position), tag, target: None }
    }

    /// The planner's observation of an action whose end pose the observation module predicted
    /// as `predicted`, the front camera having read `tag_read` when it started: under the drift
    /// model that tag (what the camera read), under the paper's model the tag readable from the
    /// prediction.
    pub fn observation_of_prediction(&self, predicted: &UavState, tag_read: Option<u32>) -> UavObservation {
        match self.drift {
            Some(_) => UavObservation { cell: self.sensing.cell_of(predicted.position), tag: tag_read, target: None },
            None => self.observation_of_estimate(predicted),
        }
    }

    /// [`Pomdp::step`] whose AR-tag fix, when the action starts with one under the drift
    /// model, has the position standard deviation `fix_sd` (m per axis) instead of
    /// `observation.tag_sd` (`None`): the belief update for a camera's fix, whose detector
    /// measured its accuracy.
    #[inline]
    pub fn step_with_fix(&self, state: &UavState, action: ActionId, fix_sd: Option<f64>, rng: &mut Rng) -> Result<Step<UavState, UavObservation>, ModelError> {
        self.check_action(action)?;
        // Under the drift model the controllers hold the measured heading: the UAV flies the
        // heading bias off it (zero under the paper's model).
        let deviation = self.dynamics.sample_deviation(rng) - f64::from(state.odometry.heading_bias);
        let (mut next, mut event, mut trig) = self.dynamics.fly(state, action, deviation, &self.airspace, self.collision_radius);
        // The target's image cell decides the reward and is part of the observation: found once.
        let obstacles = self.airspace.obstacles();
        let mut target = self.sensing.target_image_cell(&next, trig, obstacles);
        if !(event == Event::None && target.is_some()) && self.may_sight_during(state, action) {
            let sees = |s: &UavState, trig| self.sensing.target_image_cell(s, trig, obstacles).is_some();
            (next, event, trig) = self.dynamics.fly_watched(state, action, deviation, &self.airspace, self.collision_radius, &sees);
            target = self.sensing.target_image_cell(&next, trig, obstacles);
        }
        let (reward, terminal) = self.outcome_of(event, target.is_some());
        let Some(drift) = &self.drift else {
            let observation = self.sensing.observe(&next, trig, obstacles, target, rng);
            return Ok(Step { state: next, observation, reward, terminal });
        };
        let tag = self.tag_read(state);
        let o = &state.odometry;
        let start = if tag.is_some() { (drift.fix(fix_sd, rng), 0.0, [state.position[0], state.position[1]]) } else { (o.error, f64::from(o.since_fix), o.fixed_at) };
        drift.advance(state, &mut next, start, trig, rng);
        // The observation module predicted the action's end before the flight's own randomness.
        let cell = self.dead_reckoned_cell(&next, rng);
        drift.unpredicted_motion(&mut next, rng);
        drift.navigate(state, &mut next, rng);
        let observation = UavObservation { cell, tag: tag.map(|i| self.sensing.tag_id(i)), target };
        Ok(Step { state: next, observation, reward, terminal })
    }

    /// `state` as the belief holds it after an AR-tag fix that an action's flight read and the
    /// belief did not follow (one read between two planner observations), the dead reckoning
    /// reporting `estimate` since: its error is what that leaves, `since` seconds after the fix,
    /// made where the vehicle is, and the relative likelihood of the report for it (see
    /// [`Drift::fix_likelihood`]). `None` under the paper's model, whose error is not a state.
    pub fn refixed(&self, state: &UavState, estimate: [f64; 2], fix_sd: Option<f64>, since: f64) -> Option<(UavState, f64)> {
        let drift = self.drift.as_ref()?;
        let likelihood = drift.fix_likelihood(state, estimate, fix_sd, since);
        let error = [estimate[0] - state.position[0], estimate[1] - state.position[1]];
        let odometry = Odometry { error, since_fix: since as f32, fixed_at: [state.position[0], state.position[1]], ..state.odometry };
        Some((UavState { odometry, ..*state }, likelihood))
    }

    /// `state` placed by the vehicle's position fix at `fix` (world x, y): the vehicle's
    /// navigation, not the belief's flights, says where it is, so the position is the fix less
    /// the state's error, which is the fix's (the estimate is the fix; the model's flights draw
    /// that error, [`Drift::navigate`]); the rest of the state is kept. `None` where that
    /// collides or leaves the region.
    pub fn placed_by_fix(&self, state: &UavState, fix: [f64; 2]) -> Option<UavState> {
        let placed = self.estimated_at(state, fix);
        let position = placed.position;
        let odometry = Odometry { since_fix: 0.0, fixed_at: [position[0], position[1]], ..state.odometry };
        self.is_free(position).then_some(UavState { odometry, ..placed })
    }

    /// `state` placed by the position `estimate` (world x, y) its dead reckoning reports: the
    /// vehicle knows the estimate itself and only its error is uncertain, so the position is
    /// the estimate less the state's error. With `rng`, the estimate is the observation
    /// module's prediction for an action's end, and the position moves by the motion the
    /// prediction does not foresee (`observation.prediction_sd`, as [`Pomdp::step`] moves it).
    /// The planner's observation carries the estimate only to its cell; a belief left at that
    /// would let each particle's estimate wander across the cell. `None` under the paper's
    /// model, with the vehicle's own position fixes (their estimate is placed by
    /// [`Self::placed_by_fix`]), and where the position collides or leaves the region.
    pub fn placed_at_estimate(&self, state: &UavState, estimate: [f64; 2], rng: Option<&mut Rng>) -> Option<UavState> {
        let drift = self.drift.as_ref().filter(|d| d.navigation_sd().is_none())?;
        let mut placed = self.estimated_at(state, estimate);
        if let Some(rng) = rng {
            drift.unpredicted_motion(&mut placed, rng);
        }
        self.is_free(placed.position).then_some(placed)
    }

    /// `state` moved to where its dead reckoning reports `estimate` (world x, y): the estimate
    /// less the state's error.
    fn estimated_at(&self, state: &UavState, estimate: [f64; 2]) -> UavState {
        let error = state.odometry.error;
        UavState { position: [estimate[0] - error[0], estimate[1] - error[1], state.position[2]], ..*state }
    }

    /// Whether `p` lies inside the region and outside every obstacle.
    fn is_free(&self, p: Vec3) -> bool {
        self.in_region(p) && !self.collides(p)
    }

    /// Whether the belief's odometry error drifts (`planner.odometry_model = "drift"`).
    pub fn odometry_drifts(&self) -> bool {
        self.drift.is_some()
    }

    /// The floor point at the centre of image cell `[column, row]` seen from `state`.
    pub fn image_cell_center(&self, state: &UavState, cell: [u16; 2]) -> Vec3 {
        self.sensing.image_cell_center(state, state.heading.sin_cos(), cell)
    }

    /// `n` particles around a pose estimate (the odometry error around it, the estimate's
    /// heading and velocities) with target positions drawn from `targets` (or the target prior
    /// when empty): the belief a mission restarts from when the old one cannot follow.
    pub fn belief_around(&self, estimate: &UavState, targets: &[Vec3], n: usize, rng: &mut Rng) -> Result<ParticleBelief<UavState>, ModelError> {
        // With the vehicle's own navigation the estimate is its fix: the error is the fix's.
        let odometry_sd = self.sensing.odometry_sd();
        let (sd, what) = match self.drift.as_ref().and_then(odometry::Drift::navigation_sd) {
            Some(s) => ([s, s, odometry_sd[2]], "a UAV position around the estimate (sensors.position_sd)"),
            None => (odometry_sd, "a UAV position around the estimate (observation.odometry_sd)"),
        };
        let mut particles = Vec::with_capacity(n);
        for _ in 0..n {
            let position = self.sample_free(what, rng, |rng| std::array::from_fn(|i| estimate.position[i] + sd[i] * rng::standard_normal(rng)), |p| self.is_free(p))?;
            let target = match targets.len() {
                0 => self.sample_initial_state(rng)?.target,
                k => targets[rng::index(rng, k)],
            };
            let mut particle = UavState { position, target, ..*estimate };
            if let Some(d) = &self.drift {
                // Biases unknown again, and the estimate is where the dead reckoning puts the UAV.
                let unknown = d.initial(estimate.heading, [position[0], position[1]], rng);
                particle.odometry = Odometry { error: [estimate.position[0] - position[0], estimate.position[1] - position[1]], ..unknown };
            }
            particles.push(particle);
        }
        Ok(ParticleBelief::new(particles))
    }

    /// A noisy observation of `state` (Section 4.5); under the drift model, of the position its
    /// dead reckoning reports.
    pub fn observe(&self, state: &UavState, rng: &mut Rng) -> UavObservation {
        let trig = state.heading.sin_cos();
        let target = self.sensing.target_image_cell(state, trig, self.airspace.obstacles());
        match self.drift {
            Some(_) => UavObservation { cell: self.dead_reckoned_cell(state, rng), tag: self.tag_read(state).map(|i| self.sensing.tag_id(i)), target },
            None => self.sensing.observe(state, trig, self.airspace.obstacles(), target, rng),
        }
    }

    /// The tag the front camera reads from `state`, as its index.
    #[inline]
    fn tag_read(&self, state: &UavState) -> Option<usize> {
        // Most scenarios carry no tags: no trigonometry for them.
        if self.sensing.tag_count() == 0 {
            return None;
        }
        self.sensing.visible_tag(state, state.heading.sin_cos(), self.airspace.obstacles())
    }

    /// The cell of the position the dead reckoning reports for `state` (the altitude is the
    /// altimeter's, with `observation.odometry_sd`'s vertical error).
    #[inline]
    fn dead_reckoned_cell(&self, state: &UavState, rng: &mut Rng) -> [i32; 3] {
        let mut p = odometry::estimated_position(state);
        p[2] += self.sensing.odometry_sd()[2] * rng::standard_normal(rng);
        self.sensing.cell_of(p)
    }

    fn sample_free<F: FnMut(&mut Rng) -> Vec3>(&self, what: &'static str, rng: &mut Rng, mut draw: F, ok: impl Fn(Vec3) -> bool) -> Result<Vec3, ModelError> {
        for _ in 0..MAX_INITIAL_TRIES {
            let p = draw(rng);
            if ok(p) {
                return Ok(p);
            }
        }
        Err(ModelError::Sampling { what, reason: format!("{MAX_INITIAL_TRIES} draws all fell outside the region or inside obstacles") })
    }

    /// The actions whose noiseless flight clears every obstacle by `radius` and ends where
    /// `closer` holds, in action order; all those clear of the obstacles when none does.
    #[inline]
    fn collect_preferred(&self, state: &UavState, out: &mut Vec<ActionId>, radius: f64, closer: impl Fn(Vec3) -> bool) {
        out.clear();
        // `out` holds the collision-free actions, those that get closer first (in action order)
        // and the others after them; the others are dropped when any gets closer.
        let mut closing = 0;
        for a in 0..self.num_actions() {
            let (next, event, _) = self.dynamics.fly(state, a, 0.0, &self.airspace, radius);
            if event == Event::None {
                out.push(a);
                if closer(next.position) {
                    let last = out.len() - 1;
                    out.swap(closing, last);
                    closing += 1;
                }
            }
        }
        if closing > 0 {
            out.truncate(closing);
        }
    }

    pub fn summary(&self) -> ModelSummary {
        let start = UavState::at_rest(self.start, self.heading, self.target_mean);
        let fp = self.footprint(&start);
        ModelSummary {
            scenario: self.name.clone(),
            region_min: self.airspace.region().min,
            region_max: self.airspace.region().max,
            obstacles: self.airspace.obstacles().len(),
            tags: self.sensing.tag_count(),
            actions: self.action_names.clone(),
            action_duration: self.dynamics.duration(),
            discount: self.rewards.discount,
            reward_range: self.reward_range(),
            start: self.start,
            target_mean: self.target_mean,
            footprint_at_start: [2.0 * fp.half_width, 2.0 * fp.half_height],
            image_cells: self.sensing.image_cells(),
        }
    }
}

/// What `ubnav scenario check` prints about a model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelSummary {
    pub scenario: String,
    pub region_min: Vec3,
    pub region_max: Vec3,
    pub obstacles: usize,
    pub tags: usize,
    pub actions: Vec<String>,
    pub action_duration: f64,
    pub discount: f64,
    pub reward_range: (f64, f64),
    pub start: Vec3,
    pub target_mean: Vec3,
    /// Width and height (m) of the downward camera's footprint at the start altitude.
    pub footprint_at_start: [f64; 2],
    pub image_cells: [u32; 2],
}

impl Pomdp for UavModel {
    type State = UavState;
    type Observation = UavObservation;

    fn num_actions(&self) -> usize {
        self.action_names.len()
    }

    fn action_name(&self, action: ActionId) -> String {
        self.action_names.get(action).cloned().unwrap_or_else(|| format!("a{action}"))
    }

    fn discount(&self) -> f64 {
        self.rewards.discount
    }

    /// Every action can be commanded anywhere: a flight into an obstacle or out of the region is
    /// an outcome, not an illegal action.
    fn every_action_legal(&self) -> bool {
        true
    }

    /// The actions whose noiseless flight from where the dead reckoning puts the UAV clears
    /// every obstacle and stays in the region (all of them where none does): the planner never
    /// commands a flight into an obstacle it knows of. A tree that tried every action everywhere
    /// valued each place by how many of its actions collide there (its values are means over
    /// the tries) and kept away from the doors and gaps it had to pass.
    fn tree_actions(&self, state: &UavState, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        // No flight counts as closer: the collision-free ones, in action order.
        self.collect_preferred(&odometry::as_estimated(state), out, self.collision_radius, |_| false);
        if out.is_empty() {
            out.extend(0..self.num_actions());
        }
        Ok(())
    }

    fn reward_range(&self) -> (f64, f64) {
        let r = &self.rewards;
        let all = [r.detection, r.collision, r.out_of_region, r.move_cost];
        (all.iter().copied().fold(f64::INFINITY, f64::min), all.iter().copied().fold(f64::NEG_INFINITY, f64::max))
    }

    /// Equation (1): the UAV Gaussian around the take-off point, the target Gaussian around its
    /// believed location; draws inside obstacles or outside the region are redrawn. Under the
    /// drift model the horizontal position is where the hover's drift left the vehicle: the dead
    /// reckoning starts at the take-off point, where the vehicle is placed, so its error after
    /// the hover is all it does not know (`uav.start_sd` stays the vertical spread).
    fn sample_initial_state(&self, rng: &mut Rng) -> Result<UavState, ModelError> {
        let gaussian = |mean: Vec3, sd: Vec3| move |rng: &mut Rng| std::array::from_fn(|i| mean[i] + sd[i] * rng::standard_normal(rng));
        let position = self.sample_free("the UAV's start (uav.start, uav.start_sd, uav.collision_radius, planner.safety_margin)", rng, gaussian(self.start, self.start_sd), |p| self.is_free(p))?;
        let inside_obstacle = |p: Vec3| self.airspace.obstacles().iter().any(|o| o.contains(p));
        let target = self.sample_free("the target (target.locations, target.sd)", rng, gaussian(self.target_mean, self.target_sd), |p| self.in_region(p) && !inside_obstacle(p))?;
        let heading = self.heading + self.heading_sd * rng::standard_normal(rng);
        let mut state = UavState::at_rest(position, heading, target);
        if let Some(d) = &self.drift {
            state.odometry = d.initial(heading, [self.start[0], self.start[1]], rng);
            let e = state.odometry.error;
            state.position = [self.start[0] - e[0], self.start[1] - e[1], position[2]];
        }
        Ok(state)
    }

    /// Offered for inlining: the step is small next to a call's register saves and the copy of
    /// its result through memory.
    #[inline]
    fn step(&self, state: &UavState, action: ActionId, rng: &mut Rng) -> Result<Step<UavState, UavObservation>, ModelError> {
        self.step_with_fix(state, action, None, rng)
    }

    /// An optimistic value: fly the route (straight, or the guide's way round obstacles) at
    /// the fastest horizontal speed of the actions until the target is under the camera
    /// (uncertainty ignored), paying the move cost until then and the detection reward on
    /// arrival.
    fn heuristic_value(&self, state: &UavState) -> Result<Option<f64>, ModelError> {
        let (dx, dy) = (state.target[0] - state.position[0], state.target[1] - state.position[1]);
        let straight = (dx * dx + dy * dy).sqrt();
        // The guide leads to the prior's mean; a state's own target a little off it is reached
        // by about as much more or less as its straight line is longer or shorter.
        let off_mean = |d: f64| {
            let (mx, my) = (self.target_mean[0] - state.position[0], self.target_mean[1] - state.position[1]);
            (d + self.collision_radius + straight - (mx * mx + my * my).sqrt()).max(straight)
        };
        // Optimistic: the guide route's length, not its cost (above the length where the route
        // is crowded), and a state's own target in straight view by the straight line (the
        // guide's route, kept off the walls, may be longer).
        let route = match self.detour(state.position) {
            Some(_) if !self.level_line_clear(state.position, state.target) => off_mean(self.geodesic().length(state.position)),
            _ => straight,
        };
        let reach = self.sensing.footprint_reach(self.sensing.camera_height(state));
        let gap = (route - reach).max(0.0);
        let steps = (gap / self.dynamics.max_horizontal_step()).ceil().max(1.0);
        let gamma = self.rewards.discount;
        let before = if gamma < 1.0 { (1.0 - gamma.powf(steps - 1.0)) / (1.0 - gamma) } else { steps - 1.0 };
        Ok(Some(self.rewards.move_cost * before + self.rewards.detection * gamma.powf(steps - 1.0)))
    }

    /// The spatial key of the model's changes (position and target), for ABT's record of where
    /// rollouts went.
    fn place(&self, state: &UavState, out: &mut [f64]) -> usize {
        let key = crate::changes::ChangeableModel::spatial_key(self, state);
        out[..key.len()].copy_from_slice(&key);
        key.len()
    }

    /// The actions whose noiseless flight ends closer to the target without hitting anything
    /// or leaving the region (all collision-free ones when none gets closer), flown from where
    /// the dead reckoning puts the UAV, and under the drift model clear of the obstacles by the
    /// error the estimate may have (`planner.rollout_clearance`): closer along the geodesic, and
    /// where the straight line is the way closer in straight line to the state's own target.
    /// Where no flight clears the obstacles by that error, the tree's actions: those clear by
    /// the collision radius alone.
    fn preferred_actions(&self, state: &UavState, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        // The vehicle knows where it is only from its dead reckoning: a rollout that steered by
        // the particle's true position would thread every gap whatever the error, and value the
        // belief as if it were certain, so that a tag fix would never be worth its detour. One
        // that steers by the estimate but grazes the obstacles collides with half the particles
        // beside it.
        let radius = self.collision_radius + self.drift.as_ref().map_or(0.0, |d| d.clearance(state));
        let estimated = &odometry::as_estimated(state);
        match self.detour(estimated.position) {
            Some(now) => {
                let guide = self.geodesic();
                self.collect_preferred(estimated, out, radius, |p| guide.distance(p) < now - 1e-6);
            }
            None => {
                // Squared horizontal distances (this runs at every rollout step, where a square
                // root per action is dear): closer by more than 1 µm means below `(now − 1e-6)²`.
                let squared = |p: Vec3| (estimated.target[0] - p[0]).powi(2) + (estimated.target[1] - p[1]).powi(2);
                let closer = squared(estimated.position).sqrt() - 1e-6;
                self.collect_preferred(estimated, out, radius, |p| closer > 0.0 && squared(p) < closer * closer);
            }
        }
        if out.is_empty() {
            self.tree_actions(state, out)?;
        }
        Ok(())
    }

    /// The paper's model only: under the drift model the tag part depends on the state an
    /// action started from, which `next` does not hold.
    fn observation_probability(&self, next: &UavState, action: ActionId, observation: &UavObservation) -> Result<Option<f64>, ModelError> {
        self.check_action(action)?;
        if self.drift.is_some() {
            return Ok(None);
        }
        Ok(Some(self.sensing.likelihood(next, next.heading.sin_cos(), self.airspace.obstacles(), observation)))
    }
}

#[cfg(test)]
mod tests;
