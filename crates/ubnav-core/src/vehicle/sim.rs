//! The built-in multirotor simulator: attitude-rate and climb-rate commands in, true pose and
//! noisy on-board sensors out, at the runtime's rate.
//!
//! Dynamics per body axis: the tilt integrates the commanded tilt rate (both limited),
//! `V̇ = g·tan(tilt) − drag·V + disturbance`; the yaw rate and the climb rate follow their
//! commands with first-order lags; the horizontal disturbance is an Ornstein–Uhlenbeck
//! acceleration in the world frame. Sensors: optical-flow velocities and heading with white
//! noise and a per-flight bias, altitude with white noise, the front camera's AR-tag fixes and
//! the downward camera's target detections from the model's camera geometry on the true pose,
//! and, with `sensors.position_sd`, a navigation source's position fix whose error is
//! first-order Gauss–Markov (`sensors.position_correlation_time`), as GNSS errors are.

use std::sync::Arc;

use super::{Command, ControlOutput, DriverError, PositionFix, SensorReadings, TagFix, TruePose, VehicleDriver, VehicleEvent};
use crate::geometry::Vec3;
use crate::models::uav::{UavModel, UavState};
use crate::rng::{self, Rng};
use crate::scenario::{Scenario, Sensors, Vehicle};

const GRAVITY: f64 = 9.81;

#[derive(Debug, Clone)]
struct Limits {
    max_tilt: f64,
    max_tilt_rate: f64,
    max_yaw_rate: f64,
    max_climb_rate: f64,
}

#[derive(Debug, Clone)]
pub struct SimVehicle {
    model: Arc<UavModel>,
    vehicle: Vehicle,
    limits: Limits,
    sensors: Sensors,
    tag_sd: Vec3,
    /// True target position.
    target: Vec3,
    pose: TruePose,
    pitch: f64,
    roll: f64,
    yaw_rate: f64,
    climb_rate: f64,
    disturbance: [f64; 2],
    velocity_bias: [f64; 2],
    heading_bias: f64,
    /// The navigation source's position error (world x, y; with `sensors.position_sd`).
    navigation_error: [f64; 2],
    command: ControlOutput,
    event: Option<VehicleEvent>,
    rng: Rng,
}

impl SimVehicle {
    /// A vehicle hovering at `start` with `heading`, the target at `target`; `seed` drives the
    /// disturbances, sensor noise and biases.
    pub fn new(scenario: &Scenario, model: Arc<UavModel>, start: Vec3, heading: f64, target: Vec3, seed: u64) -> Self {
        let mut rng = rng::seeded(seed);
        let s = scenario.sensors.clone();
        let velocity_bias = [s.velocity_bias_sd * rng::standard_normal(&mut rng), s.velocity_bias_sd * rng::standard_normal(&mut rng)];
        let heading_bias = s.heading_bias_sd_deg.to_radians() * rng::standard_normal(&mut rng);
        let navigation_error = s.position_sd.map_or([0.0; 2], |sd| [0; 2].map(|_| sd * rng::standard_normal(&mut rng)));
        let v = &scenario.vehicle;
        Self {
            model,
            limits: Limits {
                max_tilt: v.max_tilt_deg.to_radians(),
                max_tilt_rate: v.max_tilt_rate_deg.to_radians(),
                max_yaw_rate: v.max_yaw_rate_deg.to_radians(),
                max_climb_rate: v.max_climb_rate,
            },
            vehicle: v.clone(),
            sensors: s,
            tag_sd: scenario.observation.tag_sd,
            target,
            pose: TruePose { position: start, heading, forward_velocity: 0.0, lateral_velocity: 0.0 },
            pitch: 0.0,
            roll: 0.0,
            yaw_rate: 0.0,
            climb_rate: 0.0,
            disturbance: [0.0; 2],
            velocity_bias,
            heading_bias,
            navigation_error,
            command: ControlOutput::default(),
            event: None,
            rng,
        }
    }

    fn as_state(&self) -> UavState {
        let p = &self.pose;
        UavState { position: p.position, heading: p.heading, forward_velocity: p.forward_velocity, lateral_velocity: p.lateral_velocity, target: self.target, odometry: Default::default() }
    }

    /// What is wrong with the vehicle's pose as a place to start from, if anything: the runtime
    /// starts it at a validated `uav.start`, a caller placing it by hand may not.
    pub fn start_problem(&self) -> Option<String> {
        let p = &self.pose;
        if !(p.position.iter().all(|v| v.is_finite()) && p.heading.is_finite()) {
            return Some(format!("the start {:?} and heading {} must be finite numbers", p.position, p.heading));
        }
        if !self.model.in_region(p.position) {
            return Some(format!("the start {:?} lies outside the flying region {:?}..{:?}", p.position, self.model.region().min, self.model.region().max));
        }
        self.model.collides(p.position).then(|| format!("the start {:?} is inside an obstacle or within the collision radius {} m of one", p.position, self.model.collision_radius()))
    }

    fn integrate(&mut self, dt: f64) {
        let (l, v, u) = (&self.limits, &self.vehicle, &self.command);
        let tilt_step = |tilt: f64, rate: f64| (tilt + rate.clamp(-l.max_tilt_rate, l.max_tilt_rate) * dt).clamp(-l.max_tilt, l.max_tilt);
        self.pitch = tilt_step(self.pitch, u.pitch_rate);
        self.roll = tilt_step(self.roll, u.roll_rate);
        self.yaw_rate += (u.yaw_rate.clamp(-l.max_yaw_rate, l.max_yaw_rate) - self.yaw_rate) * dt / v.yaw_lag.max(dt);
        self.climb_rate += (u.climb_rate.clamp(-l.max_climb_rate, l.max_climb_rate) - self.climb_rate) * dt / v.climb_lag.max(dt);
        // Ornstein–Uhlenbeck: stationary standard deviation disturbance_sd, correlation time tau.
        let tau = v.disturbance_tau;
        let kick = v.disturbance_sd * (2.0 * dt / tau).sqrt();
        for d in &mut self.disturbance {
            *d += -*d * dt / tau + kick * rng::standard_normal(&mut self.rng);
        }
        let p = &mut self.pose;
        let (sin, cos) = p.heading.sin_cos();
        let (dx, dy) = (self.disturbance[0], self.disturbance[1]);
        let (d_forward, d_left) = (cos * dx + sin * dy, -sin * dx + cos * dy);
        p.forward_velocity += (GRAVITY * self.pitch.tan() - v.drag * p.forward_velocity + d_forward) * dt;
        p.lateral_velocity += (GRAVITY * self.roll.tan() - v.drag * p.lateral_velocity + d_left) * dt;
        p.heading += self.yaw_rate * dt;
        p.position[0] += (cos * p.forward_velocity - sin * p.lateral_velocity) * dt;
        p.position[1] += (sin * p.forward_velocity + cos * p.lateral_velocity) * dt;
        p.position[2] += self.climb_rate * dt;
        if let Some(sd) = self.sensors.position_sd {
            let correlation = rng::gauss_markov_correlation(dt, self.sensors.position_correlation_time);
            self.navigation_error = self.navigation_error.map(|e| rng::gauss_markov(e, correlation, sd, &mut self.rng));
        }
    }

    fn read_sensors(&mut self) -> SensorReadings {
        let s = &self.sensors;
        let state = self.as_state();
        let noise = |rng: &mut Rng, sd: f64| sd * rng::standard_normal(rng);
        let tag_fix = self.model.visible_tag(&state).map(|tag| {
            let position = std::array::from_fn(|i| state.position[i] + noise(&mut self.rng, self.tag_sd[i]));
            TagFix { tag, position, pose: None }
        });
        // A navigation source's fix (GNSS, VIO, motion capture) about the true position.
        let position_fix = s.position_sd.map(|sd| PositionFix { position: [0, 1].map(|i| state.position[i] + self.navigation_error[i]), sd });
        SensorReadings {
            forward_velocity: state.forward_velocity + self.velocity_bias[0] + noise(&mut self.rng, s.velocity_sd),
            lateral_velocity: state.lateral_velocity + self.velocity_bias[1] + noise(&mut self.rng, s.velocity_sd),
            heading: state.heading + self.heading_bias + noise(&mut self.rng, s.heading_sd_deg.to_radians()),
            altitude: state.position[2] + noise(&mut self.rng, s.altitude_sd),
            tag_fix,
            position_fix,
            target_in_image: self.model.target_image_cell(&state),
        }
    }

    /// The true target position.
    pub fn target(&self) -> Vec3 {
        self.target
    }
}

impl VehicleDriver for SimVehicle {
    fn send(&mut self, command: &Command) -> Result<(), DriverError> {
        let o = &command.output;
        // A NaN rate would pass every clamp and make the pose NaN for the rest of the flight.
        for (name, v) in [("pitch_rate", o.pitch_rate), ("roll_rate", o.roll_rate), ("yaw_rate", o.yaw_rate), ("climb_rate", o.climb_rate)] {
            if !v.is_finite() {
                return Err(DriverError::Failed(format!("command {name} must be a finite number, got {v}")));
            }
        }
        self.command = command.output;
        Ok(())
    }

    fn tick(&mut self, dt: f64) -> Result<SensorReadings, DriverError> {
        // dt = 0 reads the sensors without time passing (the fake PX4 does at connection).
        if dt != 0.0
            && let Some(problem) = crate::seconds::seconds_problem(dt)
        {
            return Err(DriverError::Failed(format!("tick dt must be 0 or else it {problem}")));
        }
        if self.event.is_none() {
            self.integrate(dt);
            let p = self.pose.position;
            self.event = if self.model.collides(p) {
                Some(VehicleEvent::Collision)
            } else if !self.model.in_region(p) {
                Some(VehicleEvent::OutOfRegion)
            } else {
                None
            };
        }
        Ok(self.read_sensors())
    }

    fn truth(&self) -> Option<TruePose> {
        Some(self.pose)
    }

    fn event(&self) -> Option<VehicleEvent> {
        self.event
    }

    fn change_environment(&mut self, change: &crate::scenario::Change) -> Result<(), DriverError> {
        Arc::make_mut(&mut self.model).change(change).map(|_| ()).map_err(|e| DriverError::Failed(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::builtin;

    fn rates(output: ControlOutput) -> Command {
        Command { output, ..Default::default() }
    }

    fn sim_at(start: Vec3, edit: impl FnOnce(&mut Scenario)) -> SimVehicle {
        let mut sc = Scenario::from_toml(builtin("paper-five-obstacles").unwrap(), "five").unwrap();
        edit(&mut sc);
        let model = Arc::new(UavModel::new(&sc, 3).unwrap());
        SimVehicle::new(&sc, model, start, 90f64.to_radians(), [5.0, 6.0, 0.15], 1)
    }

    fn sim(edit: impl FnOnce(&mut Scenario)) -> SimVehicle {
        sim_at([3.0, 0.55, 0.7], edit)
    }

    fn quiet(sc: &mut Scenario) {
        sc.vehicle.disturbance_sd = 0.0;
        sc.sensors = Sensors::perfect();
    }

    #[test]
    fn tilt_accelerates_against_drag() {
        // Above the low obstacles, between the pillar and C, in a hall stretched along y.
        let mut v = sim_at([3.8, 0.55, 1.6], |sc| {
            quiet(sc);
            sc.region.max[1] = 100.0;
        });
        // Pitch forward at 10°/s for 0.5 s: 5° of tilt, then hold.
        v.send(&rates(ControlOutput { pitch_rate: 10f64.to_radians(), ..Default::default() })).unwrap();
        for _ in 0..50 {
            v.tick(0.01).unwrap();
        }
        v.send(&rates(ControlOutput::default())).unwrap();
        for _ in 0..2000 {
            v.tick(0.01).unwrap();
        }
        // Terminal velocity g·tan(5°)/drag = 9.81·0.08749/0.5 = 1.7165 m/s.
        let p = v.truth().unwrap();
        assert!((p.forward_velocity - 1.7165).abs() < 1e-3, "{p:?}");
        // Heading 90°: forward is +y.
        assert!(p.position[1] > 10.0 && (p.position[0] - 3.8).abs() < 1e-9);
        assert_eq!(v.event(), None);
    }

    #[test]
    fn tilt_and_rates_are_limited() {
        let mut v = sim(quiet);
        v.send(&rates(ControlOutput { pitch_rate: 10.0, yaw_rate: 10.0, climb_rate: 10.0, ..Default::default() })).unwrap();
        for _ in 0..100 {
            v.tick(0.01).unwrap();
        }
        assert!((v.pitch - 12f64.to_radians()).abs() < 1e-12);
        assert!((v.climb_rate - 1.0).abs() < 1e-3 && (v.yaw_rate - 100f64.to_radians()).abs() < 1e-3);
    }

    #[test]
    fn collisions_are_detected_on_the_true_pose() {
        let mut v = sim(quiet);
        // Fly forward (+y) into the pillar B at y = 2.0.
        v.send(&rates(ControlOutput { pitch_rate: 0.2, ..Default::default() })).unwrap();
        let mut t = 0.0;
        while v.event().is_none() && t < 10.0 {
            v.tick(0.01).unwrap();
            t += 0.01;
        }
        assert_eq!(v.event(), Some(VehicleEvent::Collision));
        let y = v.truth().unwrap().position[1];
        assert!(y > 1.6 && y < 1.75, "stopped at the pillar's face minus the collision radius: {y}");
    }

    #[test]
    fn the_position_fix_error_wanders_as_a_gauss_markov_process() {
        // 0.1 m per axis with a correlation time of 0.5 s, read at 100 Hz over 600 s: its
        // spread is 0.1 m, its correlation over 0.5 s e^−1 and over one reading e^−0.02; with
        // a correlation time of 0 the readings' errors are independent.
        let errors = |tau: f64| {
            let mut v = sim(|sc| {
                quiet(sc);
                (sc.sensors.position_sd, sc.sensors.position_correlation_time) = (Some(0.1), tau);
            });
            (0..60_000).map(|_| v.tick(0.01).unwrap().position_fix.unwrap().position[0] - v.truth().unwrap().position[0]).collect::<Vec<_>>()
        };
        let correlation = |e: &[f64], lag: usize| {
            let (a, b) = (&e[..e.len() - lag], &e[lag..]);
            a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>() / a.iter().map(|x| x * x).sum::<f64>()
        };
        let wandering = errors(0.5);
        let sd = (wandering.iter().map(|e| e * e).sum::<f64>() / wandering.len() as f64).sqrt();
        assert!((sd / 0.1 - 1.0).abs() < 0.1, "{sd}");
        let (half_second, reading) = (correlation(&wandering, 50), correlation(&wandering, 1));
        assert!((half_second - (-1f64).exp()).abs() < 0.07 && (reading - (-0.02f64).exp()).abs() < 0.005, "{half_second}, {reading}");
        assert!(correlation(&errors(0.0), 1).abs() < 0.02);
    }

    #[test]
    fn sensor_noise_and_bias_statistics() {
        let mut v = sim(|sc| sc.vehicle.disturbance_sd = 0.0);
        let n = 20_000;
        let readings: Vec<SensorReadings> = (0..n).map(|_| v.tick(0.01).unwrap()).collect();
        let mean = readings.iter().map(|r| r.forward_velocity).sum::<f64>() / n as f64;
        let sd = (readings.iter().map(|r| (r.forward_velocity - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!((mean - v.velocity_bias[0]).abs() < 0.002, "the optical flow is biased by the per-flight bias");
        assert!((sd - 0.05).abs() < 0.002, "white noise sd 0.05 m/s: {sd}");
        let alt = readings.iter().map(|r| r.altitude).sum::<f64>() / n as f64;
        assert!((alt - 0.7).abs() < 0.001);
    }

    #[test]
    fn cameras_report_from_the_true_pose() {
        let mut sc = Scenario::from_toml(builtin("paper-four-obstacles-tags").unwrap(), "four").unwrap();
        quiet(&mut sc);
        let model = Arc::new(UavModel::new(&sc, 0).unwrap());
        let mut v = SimVehicle::new(&sc, model.clone(), [3.0, 1.15, 0.7], 90f64.to_radians(), [3.0, 1.35, 0.15], 2);
        let r = v.tick(0.01).unwrap();
        let fix = r.tag_fix.expect("tag 1 is 0.75 m ahead");
        assert_eq!(fix.tag, 1);
        assert!((fix.position[1] - 1.15).abs() < 0.2);
        assert_eq!(r.target_in_image, Some([1, 1]));
    }

    #[test]
    fn bad_ticks_commands_and_starts_are_errors() {
        // tick(nan) and send(nan) once left the pose NaN for the rest of the flight.
        let mut v = sim(quiet);
        assert_eq!(v.start_problem(), None);
        for dt in [-1.0, f64::NAN, f64::INFINITY] {
            assert!(v.tick(dt).unwrap_err().to_string().contains("tick dt must be 0 or else it must be a positive number of seconds"), "{dt}");
        }
        v.tick(0.0).unwrap();
        let nan = ControlOutput { pitch_rate: f64::NAN, ..Default::default() };
        assert!(v.send(&rates(nan)).unwrap_err().to_string().contains("command pitch_rate must be a finite number"));
        assert!(v.truth().unwrap().position.iter().all(|x| x.is_finite()));
        assert!(sim_at([-5.0, 0.55, 0.7], quiet).start_problem().unwrap().contains("outside the flying region"));
        assert!(sim_at([3.0, 2.4, 0.7], quiet).start_problem().unwrap().contains("inside an obstacle"));
    }
}
