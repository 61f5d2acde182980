//! The dead reckoning's error as part of the state (`planner.odometry_model = "drift"`).
//!
//! The observation module integrates the optical flow's body velocities rotated by the measured
//! heading (Equation (4)), and the controllers hold the *measured* velocities and heading at
//! their references. A velocity bias `b` (body frame) and a heading bias `δ` therefore move the
//! vehicle itself: over an action of `T_a` seconds it flies `−R(Ψ)·b·T_a` off the nominal
//! flight and at the heading `Ψ* − δ`, while the estimate follows the nominal flight. The
//! estimate's error `e = estimate − truth` grows per action by
//!
//! `Δe = R(Ψ)·b·T_a + δ·(−Δy, Δx) + w`,
//!
//! `(Δx, Δy)` the true displacement and `w` the optical flow's white noise integrated over the
//! action (`sensors.velocity_sd · √(T_a / runtime.rate)` per axis). The biases are drawn once
//! per flight from `sensors.velocity_bias_sd` and `sensors.heading_bias_sd_deg`, as the
//! simulator draws them, and the error at the end of the hover is what they left during
//! `vehicle.hover_time`. The planner's position observation of an action is the position the
//! dead reckoning will report at its end, predicted when it starts (Section 3.3): the model's
//! flight plus the error. The real flight then differs from the prediction by
//! `observation.prediction_sd` (the controllers' transients, the air), which moves the vehicle
//! and its estimate alike. An AR tag read when the action starts resets the error it starts
//! with to the tag's accuracy `observation.tag_sd`: the belief spreads between fixes and
//! collapses at one. A vehicle with its own navigation (`sensors.position_sd`: GNSS, VIO,
//! motion capture) has a position fix in every reading, which holds the estimate: its error
//! ends every action as the fix's, a first-order Gauss–Markov error of that accuracy which
//! wanders from the one the action started with (`sensors.position_correlation_time`), so the
//! planner foresees an error that does not grow.


use crate::geometry::Vec3;
use crate::rng::{self, Rng};
use crate::scenario::{OdometryModel, Scenario};

use super::state::{Odometry, UavState};

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Drift {
    velocity_bias_sd: f64,
    heading_bias_sd: f64,
    /// The white noise's error over one action and over the hover (m per axis).
    step_sd: f64,
    hover_sd: f64,
    duration: f64,
    hover_time: f64,
    tag_sd: [f64; 2],
    prediction_sd: f64,
    /// The flow's white noise as an error variance per second flown (m²/s per axis).
    white_rate: f64,
    /// The accuracy of the vehicle's own position fixes (`sensors.position_sd`), if it has any.
    navigation_sd: Option<f64>,
    /// The navigation fix error's correlation over one action.
    navigation_correlation: f64,
    rollout_clearance: f64,
}

impl Drift {
    /// The drift of the scenario's sensors; `None` under the paper's independent-error model.
    pub(crate) fn new(s: &Scenario) -> Option<Self> {
        if s.planner.odometry_model == OdometryModel::Independent {
            return None;
        }
        let n = &s.sensors;
        let white = |seconds: f64| n.velocity_sd * (seconds / s.runtime.rate).sqrt();
        Some(Self {
            velocity_bias_sd: n.velocity_bias_sd,
            heading_bias_sd: n.heading_bias_sd_deg.to_radians(),
            step_sd: white(s.actions.duration),
            hover_sd: white(s.vehicle.hover_time),
            duration: s.actions.duration,
            hover_time: s.vehicle.hover_time,
            tag_sd: [s.observation.tag_sd[0], s.observation.tag_sd[1]],
            prediction_sd: s.observation.prediction_sd,
            white_rate: n.velocity_sd.powi(2) / s.runtime.rate,
            navigation_sd: n.position_sd,
            // One action between fixes: a late plan's hover lengthens it in real time, and the
            // error then wanders a little more than the model foresees.
            navigation_correlation: rng::gauss_markov_correlation(s.actions.duration, n.position_correlation_time),
            rollout_clearance: s.planner.rollout_clearance,
        })
    }

    /// The accuracy of the vehicle's own position fixes, if it has any.
    pub(crate) fn navigation_sd(&self) -> Option<f64> {
        self.navigation_sd
    }

    /// One flight's biases and the error they left at the end of the hover, at `heading`, the
    /// dead reckoning having started at the take-off point `origin`.
    pub(crate) fn initial(&self, heading: f64, origin: [f64; 2], rng: &mut Rng) -> Odometry {
        let velocity_bias = [self.velocity_bias_sd * rng::standard_normal(rng), self.velocity_bias_sd * rng::standard_normal(rng)];
        let heading_bias = (self.heading_bias_sd * rng::standard_normal(rng)) as f32;
        if let Some(sd) = self.navigation_sd {
            return Odometry { error: self.fix(Some(sd), rng), velocity_bias, heading_bias, since_fix: 0.0, fixed_at: origin };
        }
        let [dx, dy] = world(velocity_bias, heading.sin_cos(), self.hover_time);
        let error = [dx + self.hover_sd * rng::standard_normal(rng), dy + self.hover_sd * rng::standard_normal(rng)];
        Odometry { error, velocity_bias, heading_bias, since_fix: self.hover_time as f32, fixed_at: origin }
    }

    /// The vehicle's own position fix at the end of an action from `state`, where it has one:
    /// the error is the fix's, wandered on from the one the action started with (the fix's
    /// too, whatever an AR tag read meanwhile: the next reading's fix replaced it), and the
    /// fix is where the vehicle is.
    #[inline]
    pub(crate) fn navigate(&self, state: &UavState, next: &mut UavState, rng: &mut Rng) {
        if let Some(sd) = self.navigation_sd {
            let error = state.odometry.error;
            next.odometry.error = error.map(|e| rng::gauss_markov(e, self.navigation_correlation, sd, rng));
            next.odometry.since_fix = 0.0;
            next.odometry.fixed_at = [next.position[0], next.position[1]];
        }
    }

    /// How far a rollout steering by the estimate keeps off the obstacles at `state`:
    /// `planner.rollout_clearance` times the error's prior sd per axis there, from the last
    /// fix's accuracy (the tag's, or the vehicle's own navigation's), the velocity bias and the
    /// white noise integrated over the seconds since, and the heading bias turning the
    /// displacement from where that was (`σ_δ·|p − p_fix|`, 3.5 cm per metre at 2°: it
    /// dominates at a small velocity bias).
    #[inline]
    pub(crate) fn clearance(&self, state: &UavState) -> f64 {
        let Odometry { since_fix, fixed_at, .. } = state.odometry;
        let since_fix = f64::from(since_fix);
        let fix = self.navigation_sd.unwrap_or(self.tag_sd[0].max(self.tag_sd[1]));
        let p = estimated_position(state);
        let displacement_squared = (p[0] - fixed_at[0]).powi(2) + (p[1] - fixed_at[1]).powi(2);
        let variance = fix * fix + (self.velocity_bias_sd * since_fix).powi(2) + self.white_rate * since_fix + self.heading_bias_sd.powi(2) * displacement_squared;
        self.rollout_clearance * variance.sqrt()
    }

    /// What the flight does that the observation module's prediction of its end does not
    /// foresee (`observation.prediction_sd`): the vehicle and its dead reckoning move alike.
    #[inline]
    pub(crate) fn unpredicted_motion(&self, next: &mut UavState, rng: &mut Rng) {
        next.position[0] += self.prediction_sd * rng::standard_normal(rng);
        next.position[1] += self.prediction_sd * rng::standard_normal(rng);
    }

    /// The error right after an AR-tag fix whose position has standard deviation `sd` per
    /// axis, by default the tag's accuracy `observation.tag_sd`.
    #[inline]
    pub(crate) fn fix(&self, sd: Option<f64>, rng: &mut Rng) -> [f64; 2] {
        let [sx, sy] = self.fix_sd(sd);
        [sx * rng::standard_normal(rng), sy * rng::standard_normal(rng)]
    }

    /// A fix's position standard deviation per axis: `sd`, or the tag's accuracy
    /// `observation.tag_sd` when `None`.
    #[inline]
    fn fix_sd(&self, sd: Option<f64>) -> [f64; 2] {
        sd.map_or(self.tag_sd, |s| [s, s])
    }

    /// The likelihood, relative to its peak, that the dead reckoning reports `estimate` for
    /// `state`, `since` seconds after a fix whose position has standard deviation `sd` per axis
    /// (`observation.tag_sd` when `None`): the fix's error grown by the velocity bias and the
    /// white noise over those seconds, per axis.
    pub(crate) fn fix_likelihood(&self, state: &UavState, estimate: [f64; 2], sd: Option<f64>, since: f64) -> f64 {
        let [sx, sy] = self.fix_sd(sd);
        let grown = (self.velocity_bias_sd * since).powi(2) + self.white_rate * since;
        let [dx, dy] = [estimate[0] - state.position[0], estimate[1] - state.position[1]];
        (-0.5 * (dx * dx / (sx * sx + grown) + dy * dy / (sy * sy + grown))).exp()
    }

    /// Moves `next`, flown from `state` by the model's dynamics, off the nominal flight by the
    /// velocity bias, and sets its error: `error` (the error the action started with, after any
    /// fix) grown by the action, `since_fix` seconds after the last fix, made at `fixed_at`,
    /// when it started. `trig` is `(sin, cos)` of the heading at the end.
    #[inline]
    pub(crate) fn advance(&self, state: &UavState, next: &mut UavState, (error, since_fix, fixed_at): ([f64; 2], f64, [f64; 2]), trig: (f64, f64), rng: &mut Rng) {
        let o = &state.odometry;
        let heading_bias = f64::from(o.heading_bias);
        let [bx, by] = world(o.velocity_bias, trig, self.duration);
        next.position[0] -= bx;
        next.position[1] -= by;
        let (dx, dy) = (next.position[0] - state.position[0], next.position[1] - state.position[1]);
        let (wx, wy) = (rng::standard_normal(rng), rng::standard_normal(rng));
        next.odometry.error = [error[0] + bx - heading_bias * dy + self.step_sd * wx, error[1] + by + heading_bias * dx + self.step_sd * wy];
        next.odometry.since_fix = (since_fix + self.duration) as f32;
        next.odometry.fixed_at = fixed_at;
    }
}

/// A body-frame velocity held for `seconds` at the heading of `(sin, cos)`, as a world-frame
/// horizontal displacement.
#[inline]
fn world(v: [f64; 2], (sin, cos): (f64, f64), seconds: f64) -> [f64; 2] {
    [(cos * v[0] - sin * v[1]) * seconds, (sin * v[0] + cos * v[1]) * seconds]
}

/// The position the dead reckoning reports for `state`: the true one plus the error.
pub fn estimated_position(state: &UavState) -> Vec3 {
    let e = state.odometry.error;
    [state.position[0] + e[0], state.position[1] + e[1], state.position[2]]
}

/// `state` at the position its dead reckoning reports.
#[inline]
pub(crate) fn as_estimated(state: &UavState) -> UavState {
    UavState { position: estimated_position(state), ..*state }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::ParticleBelief;
    use crate::models::uav::{UavModel, UavObservation};
    use crate::pomdp::{ActionId, Pomdp};
    use crate::runtime::consistency::BeliefCheck;
    use crate::scenario::builtin;

    const FORWARD: ActionId = 0;
    const HOVER: ActionId = 6;

    fn builtin_scenario(name: &str) -> Scenario {
        Scenario::from_toml(builtin(name).unwrap(), name).unwrap()
    }

    /// The five-obstacle hall without its obstacles, with the given biases.
    fn open_hall(velocity_bias_sd: f64, heading_bias_sd_deg: f64) -> Scenario {
        let mut sc = builtin_scenario("paper-five-obstacles");
        sc.obstacles.clear();
        sc.sensors.velocity_bias_sd = velocity_bias_sd;
        sc.sensors.heading_bias_sd_deg = heading_bias_sd_deg;
        sc
    }

    fn sd(values: impl Iterator<Item = f64> + Clone) -> f64 {
        let n = values.clone().count() as f64;
        let mean = values.clone().sum::<f64>() / n;
        (values.map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt()
    }

    #[test]
    fn the_error_grows_as_the_biases_integrate_along_a_straight_flight() {
        // 0.02 m/s and 2°: after the 5 s hover and k = 8 forward actions of 1 s (heading 90°,
        // so the world x error is −b_l·t − δ·Δy and the y error b_f·t):
        //   var(e_x) = σ_b²(T_h + k·T_a)² + σ_δ²·D² + σ_h² + k·σ_w²,  var(e_y) without the δ term,
        // with the flight D = 0.48792 + 0.6·7 m (the first action from rest), the hover's white
        // noise σ_h = 0.05·√(5/100) and an action's σ_w = 0.05·√(1/100).
        let sc = open_hall(0.02, 2.0);
        let model = UavModel::new(&sc, 0).unwrap();
        let mut rng = rng::seeded(8);
        let k = 8;
        let states: Vec<UavState> = (0..20_000)
            .map(|_| {
                let mut s = model.sample_initial_state(&mut rng).unwrap();
                for _ in 0..k {
                    s = model.step(&s, FORWARD, &mut rng).unwrap().state;
                }
                s
            })
            .collect();
        let (t, flown) = (5.0 + k as f64, 0.48792 + 0.6 * (k - 1) as f64);
        let white = 0.05f64.powi(2) * (5.0 + k as f64) / 100.0;
        let var_y = (0.02 * t).powi(2) + white;
        let var_x = var_y + (2f64.to_radians() * flown).powi(2);
        let (sd_x, sd_y) = (sd(states.iter().map(|s| s.odometry.error[0])), sd(states.iter().map(|s| s.odometry.error[1])));
        assert!((sd_x / var_x.sqrt() - 1.0).abs() < 0.02, "{sd_x} against {}", var_x.sqrt());
        assert!((sd_y / var_y.sqrt() - 1.0).abs() < 0.02, "{sd_y} against {}", var_y.sqrt());
        // The vehicle flies the bias off its nominal flight, and its estimate follows the
        // nominal one: the estimated positions spread by the motion's noise alone.
        let estimated_y = sd(states.iter().map(|s| estimated_position(s)[1]));
        assert!(estimated_y < 0.3 && sd(states.iter().map(|s| s.position[1])) > estimated_y, "{estimated_y}");
    }

    #[test]
    fn a_tag_read_when_an_action_starts_resets_the_error() {
        // From (3.15, 1.15) the front camera reads T1's tag: after a hover the error is the fix's
        // and one action's drift, var = σ_tag² + σ_b²·T_a² + σ_w² = 0.03² + 0.02² + 0.005².
        let mut sc = builtin_scenario("paper-four-obstacles-tags");
        sc.sensors.velocity_bias_sd = 0.02;
        let model = UavModel::new(&sc, 0).unwrap();
        let mut rng = rng::seeded(9);
        let mut errors = Vec::new();
        for _ in 0..20_000 {
            let mut s = model.sample_initial_state(&mut rng).unwrap();
            s.position = [3.15, 1.15, 0.7];
            s.heading = 90f64.to_radians();
            s.odometry.error = [0.5, -0.4];
            let step = model.step(&s, HOVER, &mut rng).unwrap();
            assert_eq!(step.observation.tag, Some(1));
            errors.push(step.state.odometry.error);
        }
        let expected = (0.03f64.powi(2) + 0.02f64.powi(2) + 0.005f64.powi(2)).sqrt();
        for axis in 0..2 {
            let spread = sd(errors.iter().map(|e| e[axis]));
            assert!((spread / expected - 1.0).abs() < 0.02, "axis {axis}: {spread} against {expected}");
        }
    }

    #[test]
    fn the_rollouts_clearance_is_the_errors_prior_spread_since_the_last_fix() {
        // 0.02 m/s and 2°: after the 5 s hover and eight actions t = 13 s, and with the estimate
        // at (5, 6), 2 m and 5.45 m from the take-off point (3, 0.55), (the default 1.5 sds)
        // 1.5 · √(0.03² + (0.02 · 13)² + 0.05² · 13 / 100 + (0.0349066 · √33.7025)²); a tag
        // read from (3.15, 1.15) when the next action starts leaves t = 1 s and the
        // displacement from there.
        let mut sc = builtin_scenario("paper-four-obstacles-tags");
        sc.sensors.velocity_bias_sd = 0.02;
        sc.sensors.heading_bias_sd_deg = 2.0;
        let model = UavModel::new(&sc, 0).unwrap();
        let drift = Drift::new(&sc).unwrap();
        let mut rng = rng::seeded(12);
        let mut s = model.sample_initial_state(&mut rng).unwrap();
        assert_eq!((s.odometry.since_fix, s.odometry.fixed_at), (5.0, [3.0, 0.55]));
        s.position = [5.0, 6.0, 0.7];
        for _ in 0..8 {
            s = model.step(&s, HOVER, &mut rng).unwrap().state;
        }
        assert!((s.odometry.since_fix - 13.0).abs() < 1e-12);
        s.odometry.error = [5.0 - s.position[0], 6.0 - s.position[1]];
        let turned = 2f64.to_radians().powi(2) * 33.7025;
        assert!((drift.clearance(&s) - 1.5 * (0.068825 + turned).sqrt()).abs() < 1e-12);
        s.position = [3.15, 1.15, 0.7];
        s.heading = 90f64.to_radians();
        let mut fixed = model.step(&s, HOVER, &mut rng).unwrap().state;
        assert_eq!((fixed.odometry.since_fix, fixed.odometry.fixed_at), (1.0, [3.15, 1.15]));
        fixed.odometry.error = [3.15 - fixed.position[0], 2.15 - fixed.position[1]];
        let turned = 2f64.to_radians().powi(2) * 1.0;
        assert!((drift.clearance(&fixed) - 1.5 * (0.03f64.powi(2) + 0.02f64.powi(2) + 0.0025 / 100.0 + turned).sqrt()).abs() < 1e-12);
    }

    /// Particles of the filters below: three times the planner's default, which a belief that is
    /// resampled at every action needs to keep its variety of errors and biases over ten actions
    /// (with 1000, it collapses onto a few ancestors' draws and grows overconfident).
    const PARTICLES: usize = 3000;

    /// The filtered belief's checks along `actions` from one true flight of the model that does
    /// not end (a drifting vehicle may reach T1 during the hovers; such a flight is flown
    /// again). The dead reckoning starts at the take-off point, whose x (3.0 m) is a cell
    /// boundary, and the altimeter's cell can be a 5% one: an update may take a thousand draws a
    /// particle.
    fn filtered(model: &UavModel, actions: &[ActionId], rng: &mut Rng) -> Vec<BeliefCheck> {
        filtered_if(model, actions, rng, |_| true)
    }

    /// [`filtered`] along a flight whose observations `wanted` accepts.
    fn filtered_if(model: &UavModel, actions: &[ActionId], rng: &mut Rng, wanted: impl Fn(&[UavObservation]) -> bool) -> Vec<BeliefCheck> {
        let flight = loop {
            let mut truth = model.sample_initial_state(rng).unwrap();
            let steps: Vec<_> = actions.iter().map(|&a| model.step(&truth, a, rng).inspect(|s| truth = s.state).unwrap()).collect();
            if steps.iter().all(|s| !s.terminal) && wanted(&steps.iter().map(|s| s.observation).collect::<Vec<_>>()) {
                break steps;
            }
        };
        let mut belief = ParticleBelief::initial(model, PARTICLES, rng).unwrap();
        actions
            .iter()
            .zip(&flight)
            .map(|(&a, step)| {
                belief = belief.update_by_rejection(model, a, &step.observation, PARTICLES, 1000 * PARTICLES, rng).unwrap().0;
                let (truth, e) = (step.state, estimated_position(&step.state));
                BeliefCheck::new(&belief, [truth.position[0], truth.position[1]], [e[0], e[1]]).unwrap()
            })
            .collect()
    }

    #[test]
    fn the_belief_spreads_on_odometry_and_collapses_at_a_fix() {
        // Six hovers before T1 out of its tag's range, one action forward into it, one hover
        // while the fix is read.
        let mut sc = builtin_scenario("paper-four-obstacles-tags");
        sc.sensors.velocity_bias_sd = 0.03;
        sc.uav.start_sd = [0.05, 0.05, 0.05];
        let model = UavModel::new(&sc, 0).unwrap();
        let actions = [HOVER, HOVER, HOVER, HOVER, HOVER, HOVER, FORWARD, HOVER, HOVER];
        let mut rng = rng::seeded(10);
        // A flight whose drift keeps T1's tag out of the camera's range after the forward action
        // shows no fix: the eighth observation must carry the tag.
        let reads_tag = |o: &[UavObservation]| o[7].tag.is_some();
        let spread = filtered_if(&model, &actions, &mut rng, reads_tag).iter().map(|c| c.spread).collect::<Vec<_>>();
        // The dead reckoning starts at the take-off point, so on odometry the spread is the prior
        // error's: a 0.03 m/s bias for the 5 s hover and the k actions flown, √2·0.03·(5 + k) in
        // x–y (the white noise adds under 1%), 0.255 m after the first action, 0.509 m after the
        // seventh.
        for (k, s) in spread[..7].iter().enumerate() {
            let expected = 2f64.sqrt() * 0.03 * (6 + k) as f64;
            assert!((s / expected - 1.0).abs() < 0.1, "the spread grows on odometry: {spread:?}, step {k} against {expected}");
        }
        // Read at the start of the eighth action: the error is the tag's 3 cm and a second's
        // drift, √2·√(0.03² + 0.03²) = 0.06 m in x–y, beside what the observation's 0.3 m cells
        // leave of the estimate: at most a whole cell's (0.12 m in x–y for a uniform cell),
        // √(0.12² + 0.06²) = 0.134 m, less where two steps' cells overlap.
        assert!(spread[7] < 0.6 * spread[6] && (0.06..0.134 * 1.1).contains(&spread[8]), "the spread collapses at the fix: {spread:?}");
        // The paper's model shrinks the spread on odometry alone.
        sc.planner.odometry_model = OdometryModel::Independent;
        let paper = UavModel::new(&sc, 0).unwrap();
        let spread = filtered(&paper, &actions[..6], &mut rng).iter().map(|c| c.spread).collect::<Vec<_>>();
        assert!(spread[5] < spread[0] && spread[5] < 0.15, "{spread:?}");
    }

    #[test]
    fn the_belief_is_consistent_along_a_simulated_straight_flight() {
        // 60 flights of eight forward actions, the model as the world: at each step the mean
        // NEES over the flights of a consistent filter lies within the 99.9% bounds of χ²(120)/60.
        let model = UavModel::new(&open_hall(0.02, 2.0), 0).unwrap();
        let mut rng = rng::seeded(11);
        let runs = 60;
        let flights: Vec<Vec<BeliefCheck>> = (0..runs).map(|_| filtered(&model, &[FORWARD; 8], &mut rng)).collect();
        // χ²(120) at 0.0005 and 0.9995 (Wilson–Hilferty): 75.4 and 177.7.
        let (low, high) = (75.4 / runs as f64, 177.7 / runs as f64);
        for k in 0..8 {
            let mean = flights.iter().map(|f| f[k].nees).sum::<f64>() / runs as f64;
            assert!((low..=high).contains(&mean), "step {k}: mean NEES {mean} outside {low}..{high}");
        }
        let inside = flights.iter().flatten().filter(|c| c.inside_95()).count() as f64 / (8 * runs) as f64;
        assert!((0.9..=0.99).contains(&inside), "{inside}");
    }
}
