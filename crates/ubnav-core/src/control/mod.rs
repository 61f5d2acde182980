//! The motion control module (paper Section 3.2): four independent PID loops on the forward
//! velocity V_f, the lateral velocity V_l, the heading Ψ_a and the altitude z_a. They take the
//! references `a = (V_f*, V_l*, Ψ_a*, z_a*)` of the planner's action and output
//! `u = (pitch rate, roll rate, yaw rate, climb rate)` for the vehicle driver.

use crate::geometry::wrap_angle;
use crate::scenario::{Control, PidGains};
use crate::vehicle::{Command, ControlOutput, Reference};

/// A PID loop with output limits, integral clamping (anti-windup: the integral also stops
/// growing while the output saturates in the same direction) and a low-pass filtered
/// derivative on the measurement (no derivative kick when the reference jumps).
#[derive(Debug, Clone, PartialEq)]
pub struct Pid {
    kp: f64,
    ki: f64,
    kd: f64,
    output_limit: f64,
    integral_limit: f64,
    derivative_filter: f64,
    integral: f64,
    derivative: f64,
    last_measurement: Option<f64>,
}

impl Pid {
    /// `input_scale` and `output_scale` convert the loop's input and output units from the
    /// file's (degrees for angles) to the core's (radians): gains scale by output/input, the
    /// output limit by the output's, the integral limit (input·s) by the input's.
    pub fn new(g: &PidGains, input_scale: f64, output_scale: f64) -> Self {
        let gain = output_scale / input_scale;
        Self {
            kp: g.kp * gain,
            ki: g.ki * gain,
            kd: g.kd * gain,
            output_limit: g.output_limit * output_scale,
            integral_limit: g.integral_limit * input_scale,
            derivative_filter: g.derivative_filter,
            integral: 0.0,
            derivative: 0.0,
            last_measurement: None,
        }
    }

    /// One update with the error `reference − measurement` (given, so that angle loops can wrap
    /// it) and the measurement, over `dt` seconds.
    pub fn update(&mut self, error: f64, measurement: f64, dt: f64) -> f64 {
        let rate = self.last_measurement.map_or(0.0, |last| (measurement - last) / dt);
        self.last_measurement = Some(measurement);
        self.derivative += (rate - self.derivative) * dt / (self.derivative_filter + dt);
        let unclamped = self.kp * error + self.ki * self.integral - self.kd * self.derivative;
        let output = unclamped.clamp(-self.output_limit, self.output_limit);
        let pushing_further = (unclamped - output) * error > 0.0;
        if !pushing_further {
            self.integral = (self.integral + error * dt).clamp(-self.integral_limit, self.integral_limit);
        }
        output
    }

    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.derivative = 0.0;
        self.last_measurement = None;
    }
}

/// The measured states the loops close on: `ā = (V_f, V_l, Ψ_a, z_a)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measured {
    pub forward_velocity: f64,
    pub lateral_velocity: f64,
    pub heading: f64,
    pub altitude: f64,
}

/// The four loops.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionController {
    forward: Pid,
    lateral: Pid,
    heading: Pid,
    altitude: Pid,
}

impl MotionController {
    pub fn new(c: &Control) -> Self {
        let deg = 1f64.to_radians();
        Self {
            forward: Pid::new(&c.velocity, 1.0, deg),
            lateral: Pid::new(&c.velocity, 1.0, deg),
            heading: Pid::new(&c.heading, deg, deg),
            altitude: Pid::new(&c.altitude, 1.0, 1.0),
        }
    }

    /// One control period. Positive pitch rate tilts the UAV to accelerate forward, positive
    /// roll rate to accelerate to the left (the body frame of the model: x forward, y left).
    pub fn update(&mut self, r: &Reference, m: &Measured, dt: f64) -> ControlOutput {
        ControlOutput {
            pitch_rate: self.forward.update(r.forward_velocity - m.forward_velocity, m.forward_velocity, dt),
            roll_rate: self.lateral.update(r.lateral_velocity - m.lateral_velocity, m.lateral_velocity, dt),
            // The heading loop closes on the wrapped error; its derivative on the unwrapped
            // measurement would jump at ±π, so it differentiates the error's negation instead.
            yaw_rate: self.heading.update(wrap_angle(r.heading - m.heading), -wrap_angle(r.heading - m.heading), dt),
            climb_rate: self.altitude.update(r.altitude - m.altitude, m.altitude, dt),
        }
    }

    /// One control period, with its reference: what the vehicle driver is sent.
    pub fn command(&mut self, r: &Reference, m: &Measured, dt: f64) -> Command {
        Command { reference: *r, output: self.update(r, m, dt) }
    }

    pub fn reset(&mut self) {
        for pid in [&mut self.forward, &mut self.lateral, &mut self.heading, &mut self.altitude] {
            pid.reset();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains(kp: f64, ki: f64, kd: f64, limit: f64) -> PidGains {
        PidGains { kp, ki, kd, output_limit: limit, integral_limit: 10.0, derivative_filter: 0.0 }
    }

    #[test]
    fn proportional_integral_derivative_by_hand() {
        let mut pid = Pid::new(&gains(2.0, 1.0, 0.5, 100.0), 1.0, 1.0);
        // First update: no derivative yet; integral 0 before this step's contribution.
        assert_eq!(pid.update(1.0, 0.0, 0.1), 2.0);
        // Second: error 0.8, integral 0.1 (from step 1), measurement rose 0.2 in 0.1 s: rate 2,
        // unfiltered (filter 0): 2·0.8 + 1·0.1 − 0.5·2 = 0.7.
        assert!((pid.update(0.8, 0.2, 0.1) - 0.7).abs() < 1e-12);
    }

    #[test]
    fn output_saturates_and_integral_does_not_wind_up() {
        let mut pid = Pid::new(&gains(1.0, 1.0, 0.0, 0.5), 1.0, 1.0);
        for _ in 0..100 {
            assert_eq!(pid.update(2.0, 0.0, 0.1), 0.5);
        }
        // The integral did not grow while saturated: as soon as the error reverses the output
        // follows it instead of staying pinned at the limit.
        assert!(pid.update(-0.2, 0.0, 0.1) < 0.0);
    }

    #[test]
    fn degrees_in_files_become_radians() {
        // A velocity loop: 180 (deg/s)/(m/s) on 0.25 m/s is 45 deg/s; the limit is 90 deg/s.
        let mut pid = Pid::new(&gains(180.0, 0.0, 0.0, 90.0), 1.0, 1f64.to_radians());
        let out = pid.update(0.25, 0.0, 0.01);
        assert!((out - std::f64::consts::PI / 4.0).abs() < 1e-12);
        assert!((pid.update(10.0, 0.0, 0.01) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // A heading loop: 2 (deg/s)/deg on 10 degrees (in radians) is 20 deg/s, in rad/s.
        let mut pid = Pid::new(&gains(2.0, 0.0, 0.0, 90.0), 1f64.to_radians(), 1f64.to_radians());
        assert!((pid.update(10f64.to_radians(), 0.0, 0.01) - 20f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn heading_error_is_wrapped() {
        let sc = crate::scenario::Scenario::from_toml(crate::scenario::builtin("paper-five-obstacles").unwrap(), "t").unwrap();
        let mut c = MotionController::new(&sc.control);
        let r = Reference { heading: 179f64.to_radians(), ..Default::default() };
        let m = Measured { heading: -179f64.to_radians(), ..Default::default() };
        // 2 degrees the short way round (negative yaw rate), not 358 degrees the long way.
        let u = c.update(&r, &m, 0.01);
        assert!(u.yaw_rate < 0.0 && u.yaw_rate.abs() < 0.3, "{u:?}");
    }
}
