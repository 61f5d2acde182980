//! The observation module (paper Section 3.3): dead reckoning with Equation (4) from the sensed
//! body velocities and heading, position resets from AR-tag fixes and from the vehicle's own
//! position fixes where it has them (GNSS, VIO, motion capture), target detections turned
//! into world positions, and the prediction of the pose at the end of the action now executing
//! (the planner plans for `t + T_a`), turned into the POMDP's discrete observation; the belief
//! update for a camera's fix, whose heading and accuracy its detector measured.

use crate::belief::{ParticleBelief, UpdateStats};
use crate::error::ModelError;
use crate::geometry::Vec3;
use crate::models::uav::{UavModel, UavObservation, UavState};
use crate::pomdp::{ActionId, Pomdp};
use crate::rng::{self, Rng};
use crate::vehicle::{FixPose, PositionFix, SensorReadings, TagFix};

/// The estimated pose and body velocities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub position: Vec3,
    pub heading: f64,
    pub forward_velocity: f64,
    pub lateral_velocity: f64,
}

impl Estimate {
    fn as_state(&self, target: Vec3) -> UavState {
        UavState { position: self.position, heading: self.heading, forward_velocity: self.forward_velocity, lateral_velocity: self.lateral_velocity, target, odometry: Default::default() }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct ObservationModule {
    estimate: Estimate,
    /// The fix of the latest reading and how many fixes were applied.
    last_fix: Option<TagFix>,
    fixes: usize,
    /// The latest fix since [`Self::take_fix`] last ran, with the seconds dead reckoned since.
    untaken_fix: Option<(TagFix, f64)>,
    /// The vehicle's position fix applied in the latest reading.
    position_fix: Option<PositionFix>,
    detection: Option<[u16; 2]>,
}

impl ObservationModule {
    /// Dead reckoning starts at the take-off point with the measured heading.
    pub fn new(start: Vec3, heading: f64) -> Self {
        Self { estimate: Estimate { position: start, heading, forward_velocity: 0.0, lateral_velocity: 0.0 }, last_fix: None, fixes: 0, untaken_fix: None, position_fix: None, detection: None }
    }

    /// One sensor period of `dt` seconds. Equation (4) integrates the body velocities rotated by
    /// the measured heading; the altitude is the altimeter's; a tag fix replaces the horizontal
    /// position (the altimeter stays the better altitude source), and so does the vehicle's
    /// position fix in a reading without a tag fix (a camera's centimetres beat a GNSS fix).
    pub fn update(&mut self, r: &SensorReadings, dt: f64) {
        let e = &mut self.estimate;
        e.heading = r.heading;
        e.forward_velocity = r.forward_velocity;
        e.lateral_velocity = r.lateral_velocity;
        let (sin, cos) = r.heading.sin_cos();
        e.position[0] += (cos * r.forward_velocity - sin * r.lateral_velocity) * dt;
        e.position[1] += (sin * r.forward_velocity + cos * r.lateral_velocity) * dt;
        e.position[2] = r.altitude;
        self.last_fix = r.tag_fix;
        if let Some((_, since)) = &mut self.untaken_fix {
            *since += dt;
        }
        if let Some(fix) = r.tag_fix {
            e.position[0] = fix.position[0];
            e.position[1] = fix.position[1];
            self.fixes += 1;
            self.untaken_fix = Some((fix, 0.0));
        }
        self.position_fix = r.position_fix.filter(|_| r.tag_fix.is_none());
        if let Some(fix) = self.position_fix {
            e.position[0] = fix.position[0];
            e.position[1] = fix.position[1];
            // The camera's fix no longer holds the estimate: the belief follows this one.
            self.untaken_fix = None;
        }
        self.detection = r.target_in_image;
    }

    pub fn estimate(&self) -> Estimate {
        self.estimate
    }

    /// The fix of the latest reading.
    pub fn fix_read(&self) -> Option<TagFix> {
        self.last_fix
    }

    /// The vehicle's position fix applied in the latest reading.
    pub fn position_fix_read(&self) -> Option<PositionFix> {
        self.position_fix
    }

    /// The latest fix applied since the last call, and the seconds dead reckoned since it:
    /// the planner follows each action's observation, and a fix read while an action flew
    /// reaches its belief through the next one (see [`belief_after_missed_fix`]).
    pub fn take_fix(&mut self) -> Option<(TagFix, f64)> {
        self.untaken_fix.take()
    }

    /// Tag fixes applied so far.
    pub fn fixes(&self) -> usize {
        self.fixes
    }

    /// The target's image cell in the latest reading.
    pub fn detection(&self) -> Option<[u16; 2]> {
        self.detection
    }

    /// The estimated pose at the end of `action` started now: the model's noiseless transition
    /// (the characteristic step responses from the current estimate to the action's references),
    /// unobstructed: the controllers fly on whatever the planner's margins say.
    pub fn predict(&self, model: &UavModel, action: ActionId) -> Estimate {
        let s = model.fly_unobstructed(&self.estimate.as_state([0.0; 3]), action);
        Estimate { position: s.position, heading: s.heading, forward_velocity: s.forward_velocity, lateral_velocity: s.lateral_velocity }
    }

    /// The POMDP observation of the pose predicted for the end of the action starting now: its
    /// position cell and, under the drift model, the tag the front camera read in the latest
    /// reading (under the paper's model, the tag it would read from the prediction). The target
    /// part is empty: a mission ends when the downward camera sees the target.
    pub fn observation(&self, model: &UavModel, pose: &Estimate) -> UavObservation {
        model.observation_of_prediction(&pose.as_state([0.0; 3]), self.last_fix.map(|f| f.tag))
    }

    /// The world position of a target seen in image cell `cell` from the current estimate: the
    /// cell's centre on the floor.
    pub fn target_world_position(&self, model: &UavModel, cell: [u16; 2]) -> Vec3 {
        model.image_cell_center(&self.estimate.as_state([0.0; 3]), cell)
    }
}

/// The drift model's belief after `action` with `observation`, whose tag the front camera read
/// with `fix`'s accuracy when the action started: a particle's successor is kept with the
/// likelihood of the fix's heading for the particle's true heading (so the heading sensor's
/// bias, the measured heading less the true one, is conditioned on it), its error reset with
/// the fix's position accuracy, and the successors matching `observation` are kept as in
/// [`ParticleBelief::update_by_rejection`].
pub fn belief_after_fix(model: &UavModel, belief: &ParticleBelief<UavState>, action: ActionId, observation: &UavObservation, fix: &FixPose, target: usize, max_attempts: usize, rng: &mut Rng) -> Result<(ParticleBelief<UavState>, UpdateStats), ModelError> {
    let successor = |s: &UavState, rng: &mut Rng| {
        if rng::uniform(rng) >= fix.heading_likelihood(s.heading) {
            return Ok(None);
        }
        model.step_with_fix(s, action, Some(fix.position_sd), rng).map(Some)
    };
    belief.filter_by_rejection(successor, observation, target, max_attempts, rng)
}

/// The drift model's belief after `action` with `observation`, the vehicle's position `fix`
/// holding the estimate when the action started: each particle is placed by the fix
/// ([`UavModel::placed_by_fix`]; a model that flies the vehicle a little faster or slower than
/// it truly does would otherwise carry the belief off the fixes, step by step, until no
/// particle matched), and the successors matching `observation` are kept as in
/// [`ParticleBelief::update_by_rejection`].
#[allow(clippy::too_many_arguments)]
pub fn belief_after_position_fix(model: &UavModel, belief: &ParticleBelief<UavState>, action: ActionId, observation: &UavObservation, fix: &PositionFix, target: usize, max_attempts: usize, rng: &mut Rng) -> Result<(ParticleBelief<UavState>, UpdateStats), ModelError> {
    let successor = |s: &UavState, rng: &mut Rng| match model.placed_by_fix(s, fix.position) {
        Some(placed) => model.step(&placed, action, rng).map(Some),
        None => Ok(None),
    };
    belief.filter_by_rejection(successor, observation, target, max_attempts, rng)
}

/// The drift model's belief after `action` with `observation`, an AR-tag `fix` having reset the
/// dead reckoning `since` seconds before the action started and after the belief last followed
/// an observation, the dead reckoning reporting `estimate` when the action started: a particle
/// is kept with the likelihood of that report for its position (the fix's accuracy grown over
/// those seconds, [`UavModel::refixed`]) and of the fix's heading for its heading, its error
/// becomes the one the report leaves, and the successors matching `observation` are kept as in
/// [`ParticleBelief::update_by_rejection`].
#[allow(clippy::too_many_arguments)]
pub fn belief_after_missed_fix(model: &UavModel, belief: &ParticleBelief<UavState>, action: ActionId, observation: &UavObservation, (fix, since): (&TagFix, f64), estimate: [f64; 2], target: usize, max_attempts: usize, rng: &mut Rng) -> Result<(ParticleBelief<UavState>, UpdateStats), ModelError> {
    let successor = |s: &UavState, rng: &mut Rng| {
        let Some((refixed, likelihood)) = model.refixed(s, estimate, fix.pose.map(|p| p.position_sd), since) else {
            return model.step(s, action, rng).map(Some);
        };
        let heading = fix.pose.map_or(1.0, |p| p.heading_likelihood(s.heading));
        if rng::uniform(rng) >= likelihood * heading {
            return Ok(None);
        }
        model.step(&refixed, action, rng).map(Some)
    };
    belief.filter_by_rejection(successor, observation, target, max_attempts, rng)
}

/// The drift model's belief placed by the position `estimate` the dead reckoning reports, or
/// with `rng` the one the observation module predicted for an action's end
/// ([`UavModel::placed_at_estimate`]): the particles that can be placed so. `None` where the
/// model places no belief so (the paper's model, the vehicle's own position fixes) or no
/// particle can be placed (the estimate inside an obstacle for every error the belief holds).
pub fn belief_at_estimate(model: &UavModel, belief: &ParticleBelief<UavState>, estimate: [f64; 2], mut rng: Option<&mut Rng>) -> Option<ParticleBelief<UavState>> {
    let placed: Vec<UavState> = belief.particles().iter().filter_map(|s| model.placed_at_estimate(s, estimate, rng.as_deref_mut())).collect();
    (!placed.is_empty()).then(|| ParticleBelief::new(placed))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{OdometryModel, Scenario, builtin};

    fn model_with(odometry: OdometryModel) -> UavModel {
        let mut sc = Scenario::from_toml(builtin("paper-four-obstacles-tags").unwrap(), "four").unwrap();
        sc.planner.odometry_model = odometry;
        UavModel::new(&sc, 0).unwrap()
    }

    fn model() -> UavModel {
        model_with(OdometryModel::Drift)
    }

    fn reading(vf: f64, vl: f64, heading_deg: f64) -> SensorReadings {
        SensorReadings { forward_velocity: vf, lateral_velocity: vl, heading: heading_deg.to_radians(), altitude: 0.7, ..SensorReadings::default() }
    }

    #[test]
    fn dead_reckoning_is_equation_4() {
        let mut m = ObservationModule::new([0.0, 0.0, 0.7], 0.0);
        // 1 s at V_f = 0.6 heading 90°: +0.6 m in y. Then 1 s at V_l = 0.3 heading 0°: +0.3 in y.
        for _ in 0..100 {
            m.update(&reading(0.6, 0.0, 90.0), 0.01);
        }
        for _ in 0..100 {
            m.update(&reading(0.0, 0.3, 0.0), 0.01);
        }
        let p = m.estimate().position;
        assert!(p[0].abs() < 1e-12 && (p[1] - 0.9).abs() < 1e-12, "{p:?}");
    }

    #[test]
    fn tag_fix_resets_the_horizontal_position() {
        let mut m = ObservationModule::new([0.0, 0.0, 0.7], 0.0);
        let mut r = reading(0.0, 0.0, 90.0);
        r.tag_fix = Some(TagFix { tag: 4, position: [1.0, 2.0, 0.9], pose: None });
        m.update(&r, 0.01);
        assert_eq!(m.estimate().position, [1.0, 2.0, 0.7]);
        assert_eq!(m.fixes(), 1);
    }

    #[test]
    fn prediction_follows_the_step_responses_and_observations_discretise_it() {
        let model = model();
        let m = ObservationModule::new([3.0, 1.0, 0.7], 90f64.to_radians());
        let p = m.predict(&model, 0);
        // Forward from rest: 0.6·0.1·8.132 = 0.48792 m along +y (the default velocity response).
        assert!((p.position[1] - 1.48792).abs() < 1e-9);
        let o = m.observation(&model, &p);
        assert_eq!(o.cell, [10, 4, 2]);
        // The drift model's tag is the one the camera read: none yet.
        assert_eq!((o.tag, o.target), (None, None));
        // The paper's model predicts it: from (3.0, 1.488) the tag of T1 (3.0, 1.9, 0.8) is
        // 0.4 m ahead, visible.
        let paper = model_with(OdometryModel::Independent);
        assert_eq!(m.observation(&paper, &p), UavObservation { cell: [10, 4, 2], tag: Some(1), target: None });
    }

    #[test]
    fn the_drift_models_tag_is_the_latest_reading() {
        let model = model();
        let mut m = ObservationModule::new([3.0, 1.0, 0.7], 90f64.to_radians());
        let mut r = reading(0.0, 0.0, 90.0);
        r.tag_fix = Some(TagFix { tag: 4, position: [1.0, 2.0, 0.9], pose: None });
        m.update(&r, 0.01);
        let p = m.predict(&model, 6);
        assert_eq!(m.observation(&model, &p).tag, Some(4));
        m.update(&reading(0.0, 0.0, 90.0), 0.01);
        assert_eq!(m.observation(&model, &p).tag, None);
    }

    #[test]
    fn target_detections_become_world_positions() {
        let model = model();
        let m = ObservationModule::new([3.0, 1.0, 1.0], 90f64.to_radians());
        // Centre cell of a 3×3 grid: the footprint centre, 0.2256 m ahead at 1 m altitude.
        let p = m.target_world_position(&model, [1, 1]);
        assert!((p[0] - 3.0).abs() < 1e-12 && (p[1] - 1.2256).abs() < 1e-12 && p[2] == 0.0);
    }

    /// A belief of `n` particles hovering 0.85 m in front of T1's tag, the true headings spread
    /// by 2° about the measured 90° (each particle's heading bias the measured less the true),
    /// and its update after a hover with `fix` (`None`: the model's own, a synthetic fix).
    fn after_hover_fix(fix: Option<FixPose>, n: usize) -> Vec<UavState> {
        let mut sc = Scenario::from_toml(builtin("paper-four-obstacles-tags").unwrap(), "four").unwrap();
        sc.sensors.velocity_bias_sd = 0.0;
        let model = UavModel::new(&sc, 0).unwrap();
        let mut rng = crate::rng::seeded(21);
        let particles = (0..n)
            .map(|_| {
                let mut s = model.sample_initial_state(&mut rng).unwrap();
                s.position = [3.15, 1.05, 0.7];
                s.heading = (90.0 + 2.0 * rng::standard_normal(&mut rng)).to_radians();
                s.odometry.heading_bias = (90f64.to_radians() - s.heading) as f32;
                s.odometry.error = [0.5, -0.4];
                s
            })
            .collect();
        let belief = ParticleBelief::new(particles);
        // The estimate stays in the cell of (3.15, 1.05, 0.7), 0.15 m from its sides.
        let seen = UavObservation { cell: [10, 3, 2], tag: Some(1), target: None };
        let updated = match fix {
            Some(f) => belief_after_fix(&model, &belief, HOVER, &seen, &f, n, 100 * n, &mut rng),
            None => belief.update_by_rejection(&model, HOVER, &seen, n, 100 * n, &mut rng),
        };
        updated.unwrap().0.into_particles()
    }

    const HOVER: ActionId = 6;

    fn mean_sd(v: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
        let n = v.clone().count() as f64;
        let mean = v.clone().sum::<f64>() / n;
        (mean, (v.map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt())
    }

    #[test]
    fn a_cameras_fix_resets_the_error_to_its_accuracy_and_conditions_the_heading_bias() {
        // A fix read at 91° ± 1° with 4.5 cm per axis. The heading bias's prior is −(2° N(0, 1))
        // about 0; the fix's likelihood of the true heading ψ = 90° − δ is N(91°, 1°), so the
        // posterior of δ has the mean −(90/4 + 91/1)/(1/4 + 1) + 90 = −0.8° and the sd
        // (1/4 + 1)^−½ = 0.894°. The error after the hover is the fix's and the hover's white
        // noise, √(0.045² + 0.005²) = 0.04528 m per axis, times 0.9944 for the cell's sides at
        // 0.15 m = 3.31 sd (a truncated normal's spread).
        let fix = FixPose { heading: 91f64.to_radians(), position_sd: 0.045, heading_sd: 1f64.to_radians() };
        let after = after_hover_fix(Some(fix), 4000);
        let (bias, bias_sd) = mean_sd(after.iter().map(|s| f64::from(s.odometry.heading_bias).to_degrees()));
        assert!((bias + 0.8).abs() < 0.05 && (bias_sd / 0.894 - 1.0).abs() < 0.04, "heading bias {bias}° ± {bias_sd}°");
        let expected = 0.04528 * 0.9944;
        for axis in 0..2 {
            let (mean, sd) = mean_sd(after.iter().map(|s| s.odometry.error[axis]));
            assert!(mean.abs() < 0.004 && (sd / expected - 1.0).abs() < 0.04, "axis {axis}: {mean} ± {sd} against {expected}");
        }
        // A synthetic fix: the model's own update, the error reset to observation.tag_sd
        // (√(0.03² + 0.005²) = 0.0304 m) and the heading bias's prior kept (2°).
        let synthetic = after_hover_fix(None, 4000);
        let (_, bias_sd) = mean_sd(synthetic.iter().map(|s| f64::from(s.odometry.heading_bias).to_degrees()));
        let (_, sd) = mean_sd(synthetic.iter().map(|s| s.odometry.error[0]));
        assert!((bias_sd / 2.0 - 1.0).abs() < 0.04 && (sd / 0.0304 - 1.0).abs() < 0.04, "{bias_sd}° {sd} m");
    }

    #[test]
    fn a_fix_read_mid_action_puts_the_belief_about_the_estimate_it_left() {
        // True positions spread 0.3 m per axis about the estimate (3.15, 1.05) it reports 0.5 s
        // after a fix of 4.5 cm, at a velocity bias of 0.04 m/s: the report's likelihood has
        // σ² = 0.045² + (0.04·0.5)² + σ_v²/rate·0.5 per axis, the positions' posterior the
        // variance (1/0.3² + 1/σ²)⁻¹, and the hover then adds each particle's own bias,
        // (0.04·T_a)², and observation.prediction_sd². The error is what the report leaves: the
        // estimate after the hover, position + error, is the report moved by the flow's white
        // noise over the hover and by prediction_sd (which moves the vehicle and its estimate).
        let mut sc = Scenario::from_toml(builtin("paper-five-obstacles").unwrap(), "five").unwrap();
        sc.sensors.velocity_bias_sd = 0.04;
        let model = UavModel::new(&sc, 0).unwrap();
        let mut rng = crate::rng::seeded(5);
        let (estimate, since, n) = ([3.15, 1.05], 0.5, 4000);
        let particles = (0..n)
            .map(|_| {
                let mut s = model.sample_initial_state(&mut rng).unwrap();
                s.position = [estimate[0] + 0.3 * rng::standard_normal(&mut rng), estimate[1] + 0.3 * rng::standard_normal(&mut rng), 0.7];
                s.heading = 90f64.to_radians();
                s.odometry.heading_bias = 0.0;
                s
            })
            .collect();
        let fix = TagFix { tag: 1, position: [estimate[0], estimate[1], 0.8], pose: Some(FixPose { heading: 90f64.to_radians(), position_sd: 0.045, heading_sd: 1f64.to_radians() }) };
        // The estimate in the middle of its cell, in the open (no tag in the scenario).
        let seen = UavObservation { cell: [10, 3, 2], tag: None, target: None };
        let (after, _) = belief_after_missed_fix(&model, &ParticleBelief::new(particles), HOVER, &seen, (&fix, since), estimate, n, 100 * n, &mut rng).unwrap();
        let after = after.into_particles();
        let likelihood = 0.045f64.powi(2) + (0.04f64 * since).powi(2) + sc.sensors.velocity_sd.powi(2) / sc.runtime.rate * since;
        let posterior = 1.0 / (1.0 / 0.09 + 1.0 / likelihood);
        let expected = (posterior + (0.04 * sc.actions.duration).powi(2) + sc.observation.prediction_sd.powi(2)).sqrt();
        let moved = (sc.observation.prediction_sd.powi(2) + sc.sensors.velocity_sd.powi(2) / sc.runtime.rate * sc.actions.duration).sqrt();
        for axis in 0..2 {
            let (mean, sd) = mean_sd(after.iter().map(|s| s.position[axis]));
            assert!((mean - estimate[axis]).abs() < 0.004 && (sd / expected - 1.0).abs() < 0.05, "axis {axis}: {mean} ± {sd} against {expected}");
            let (reported, spread) = mean_sd(after.iter().map(|s| s.position[axis] + s.odometry.error[axis]));
            assert!((reported - estimate[axis]).abs() < 0.003 && (spread / moved - 1.0).abs() < 0.05, "axis {axis}: the estimate {reported} ± {spread} against {moved}");
        }
    }

    #[test]
    fn a_position_fix_holds_the_estimate_unless_a_tag_fix_came_with_it() {
        let mut m = ObservationModule::new([0.0, 0.0, 0.7], 0.0);
        let fix = PositionFix { position: [1.0, 2.0], sd: 0.3 };
        let mut r = reading(0.6, 0.0, 0.0);
        r.position_fix = Some(fix);
        m.update(&r, 0.01);
        assert_eq!((m.estimate().position, m.position_fix_read()), ([1.0, 2.0, 0.7], Some(fix)));
        // A camera's fix in the same reading is the better one; the belief follows it.
        r.tag_fix = Some(TagFix { tag: 4, position: [1.5, 2.5, 0.9], pose: None });
        m.update(&r, 0.01);
        assert_eq!((m.estimate().position, m.position_fix_read()), ([1.5, 2.5, 0.7], None));
        // The next position fix holds the estimate again: no camera's fix is left to catch up on.
        r.tag_fix = None;
        m.update(&r, 0.01);
        assert_eq!((m.estimate().position, m.take_fix(), m.fixes()), ([1.0, 2.0, 0.7], None, 1));
    }

    #[test]
    fn a_position_fix_places_the_belief_about_it_wherever_the_belief_was() {
        // The particles are 0.5 m from the fix, their errors the fix's (0.1 m): after a hover
        // the positions are the fix's spread about it, grown by observation.prediction_sd, and
        // the next fix (position + error) is off the fix by the error's wander over the action
        // (correlation ρ) and prediction_sd: (1 − ρ)² + (1 − ρ²) of the fix's variance.
        let mut sc = Scenario::from_toml(builtin("paper-five-obstacles").unwrap(), "five").unwrap();
        sc.sensors.velocity_bias_sd = 0.0;
        sc.sensors.position_sd = Some(0.1);
        let model = UavModel::new(&sc, 0).unwrap();
        let mut rng = crate::rng::seeded(8);
        let fix = PositionFix { position: [3.15, 1.05], sd: 0.1 };
        let n = 4000;
        let particles = (0..n)
            .map(|_| {
                let mut s = model.sample_initial_state(&mut rng).unwrap();
                (s.position, s.heading) = ([3.55, 0.75, 0.7], 90f64.to_radians());
                s.odometry.error = [0; 2].map(|_| fix.sd * crate::rng::standard_normal(&mut rng));
                s.odometry.heading_bias = 0.0;
                s
            })
            .collect();
        let seen = UavObservation { cell: [10, 3, 2], tag: None, target: None };
        let (after, stats) = belief_after_position_fix(&model, &ParticleBelief::new(particles), HOVER, &seen, &fix, n, 100 * n, &mut rng).unwrap();
        assert_eq!(stats.accepted, n);
        let after = after.into_particles();
        let expected = (fix.sd.powi(2) + sc.observation.prediction_sd.powi(2)).sqrt();
        let rho = crate::rng::gauss_markov_correlation(sc.actions.duration, sc.sensors.position_correlation_time);
        let moved = (sc.observation.prediction_sd.powi(2) + fix.sd.powi(2) * ((1.0 - rho).powi(2) + 1.0 - rho * rho)).sqrt();
        for axis in 0..2 {
            let (mean, sd) = mean_sd(after.iter().map(|s| s.position[axis]));
            assert!((mean - fix.position[axis]).abs() < 0.006 && (sd / expected - 1.0).abs() < 0.05, "axis {axis}: {mean} ± {sd} against {expected}");
            let (reported, spread) = mean_sd(after.iter().map(|s| s.position[axis] + s.odometry.error[axis]));
            assert!((reported - fix.position[axis]).abs() < 0.003 && (spread / moved - 1.0).abs() < 0.05, "axis {axis}: the estimate {reported} ± {spread} against {moved}");
        }
    }

    #[test]
    fn a_fix_heading_likelihood_is_a_wrapped_gaussian_relative_to_its_peak() {
        let fix = FixPose { heading: 0.1, position_sd: 0.03, heading_sd: 0.05 };
        assert_eq!(fix.heading_likelihood(0.1), 1.0);
        // Two sds off: exp(−2).
        assert!((fix.heading_likelihood(0.0) - (-2f64).exp()).abs() < 1e-12);
        // 3.1 rad against −3.1 rad is 2π − 6.2 = 0.0832 rad apart, across ±π.
        let across = FixPose { heading: 3.1, ..fix };
        assert!((across.heading_likelihood(-3.1) - (-0.5 * ((2.0 * std::f64::consts::PI - 6.2) / 0.05f64).powi(2)).exp()).abs() < 1e-12);
    }
}
