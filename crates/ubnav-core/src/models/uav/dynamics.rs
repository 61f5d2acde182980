//! The transition function of Section 4.4.
//!
//! Within one action the four controlled states follow their characteristic step responses
//! (Figure 2, tables in the scenario): `v(t) = v₀ + (v* − v₀)·r_v(t)`, `Ψ(t) = Ψ₀ + (Ψ* − Ψ₀)·r_Ψ(t)`,
//! `z(t) = z₀ + Δz*·r_z(t)`. The position follows Equations (2)–(3) applied at each table
//! interval with the interval's mean velocity (trapezoidal rule) and the heading plus the
//! deviation σ_a, drawn once per action from N(0, sd) restricted to (−limit, limit). When the
//! command does not change, the responses act on a zero difference and Equation (2) is recovered
//! exactly. The flight stops at the first interval end that collides or leaves the region.
//!
//! A velocity step larger than the actions' largest speed (a reversal, at most twice it) meets
//! the vehicle's tilt limit: its response `r_v` is the scenario's reversal table blended with
//! the unit step's by the step's size, per axis.

use crate::geometry::{Aabb, Vec3, greater, lesser, wrap_angle};
use crate::pomdp::ActionId;
use crate::rng::{self, Rng};
use crate::scenario::{Scenario, validate_step_intervals};

use super::airspace::Airspace;
use super::state::UavState;

/// One action's references for the four controllers (radians for the heading).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    pub forward: f64,
    pub lateral: f64,
    pub climb: f64,
    pub heading: f64,
    /// `(sin, cos)` of `heading`, so that headings near the reference need no trigonometry.
    pub heading_trig: (f64, f64),
}

impl Command {
    /// `(sin, cos)` of `angle`, cheaply when it is close to the reference heading.
    #[inline]
    pub fn trig_near(&self, angle: f64) -> (f64, f64) {
        let (sin, cos) = self.heading_trig;
        rotated(sin, cos, self.heading, wrap_angle(angle - self.heading))
    }
}

/// What ended a flight early.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    None,
    Collision,
    OutOfRegion,
}

#[derive(Debug, Clone)]
pub(crate) struct Dynamics {
    commands: Vec<Command>,
    duration: f64,
    dt: f64,
    /// The velocity response to a step of up to `reversal_from` (m/s), and to a step of twice
    /// that (a reversal); steps in between blend them ([`blend`]).
    velocity: VelocityResponse,
    reversal: VelocityResponse,
    reversal_from: f64,
    per_reversal_from: f64,
    /// Interval means of the heading response, `(r[k] + r[k+1]) / 2`.
    heading_mid: Vec<f64>,
    /// Altitude response at the end of each interval, `r_z[k+1]`.
    altitude_end: Vec<f64>,
    /// Heading response at the end of each interval, `r[k+1]`.
    heading_end: Vec<f64>,
    heading_final: f64,
    /// Taylor coefficients `(−1)^⌊n/2⌋ Σ_k (h_k − h_final)^n / n!` (h: heading means) for the
    /// closed-form displacement of [`Dynamics::displacement`].
    heading_moments: [f64; MOMENTS],
    /// The largest `max(|m|, |1 − m|)` over the velocity interval means `m` of both responses.
    velocity_mid_spread: f64,
    altitude_low: f64,
    altitude_high: f64,
    deviation_sd: f64,
    deviation_limit: f64,
}

/// Heading changes below this (radians) use the polynomial rotation of the fast path.
const SMALL_TURN: f64 = 0.25;

/// Taylor terms of the closed-form displacement (exact to ~1e-11 m below `SMALL_TURN`).
const MOMENTS: usize = 10;

/// At most this many obstacles are pre-selected per action; beyond it every obstacle is checked.
const NEARBY_CAPACITY: usize = 8;

/// The interval means `(r[k] + r[k+1]) / 2` of a response table of `n` intervals.
fn interval_means(table: &[f64], n: usize) -> Vec<f64> {
    (0..n).map(|k| 0.5 * (table[k] + table[k + 1])).collect()
}

/// Taylor coefficients `(−1)^⌊j/2⌋ Σ_k w_k (h_k − h_final)^j / j!` of the heading means `h`.
fn moments(heading_mid: &[f64], heading_final: f64, weight: impl Fn(usize) -> f64) -> [f64; MOMENTS] {
    let mut factorial = 1.0;
    std::array::from_fn(|j| {
        factorial *= j.max(1) as f64;
        let sign = if j % 4 < 2 { 1.0 } else { -1.0 };
        sign / factorial * (0..heading_mid.len()).map(|k| weight(k) * (heading_mid[k] - heading_final).powi(j as i32)).sum::<f64>()
    })
}

/// One velocity step response and what the closed forms need of it.
#[derive(Debug, Clone)]
struct VelocityResponse {
    /// Interval means `m_k`, values at the interval ends `r[k+1]`, and the final value.
    mid: Vec<f64>,
    end: Vec<f64>,
    last: f64,
    /// [`moments`] weighted by the means, for [`Dynamics::displacement`].
    moments: [f64; MOMENTS],
    /// The means in ascending order and their prefix sums (from 0), for [`Self::abs_sum`].
    sorted: Vec<f64>,
    prefix: Vec<f64>,
    total: f64,
    /// The number of intervals.
    count: f64,
    /// The lowest and highest mean, for the swept volume of an action.
    low: f64,
    high: f64,
}

impl VelocityResponse {
    fn new(table: &[f64], n: usize, heading_mid: &[f64], heading_final: f64) -> Self {
        let mid = interval_means(table, n);
        let mut sorted = mid.clone();
        sorted.sort_by(f64::total_cmp);
        let prefix: Vec<f64> = std::iter::once(0.0)
            .chain(sorted.iter().scan(0.0, |sum, m| {
                *sum += m;
                Some(*sum)
            }))
            .collect();
        Self {
            moments: moments(heading_mid, heading_final, |k| mid[k]),
            end: table[1..].to_vec(),
            last: table[n],
            total: prefix[n],
            count: n as f64,
            low: sorted[0],
            high: sorted[n - 1],
            sorted,
            prefix,
            mid,
        }
    }

    /// `Σ_k |a + b·m_k|` over the interval means `m_k`, without a pass over them: along the
    /// sorted means the terms are monotone, so they change sign at most once and each side
    /// sums to `a·count + b·(sum of its means)`.
    #[inline]
    fn abs_sum(&self, a: f64, b: f64) -> f64 {
        let first_negative = a + b * self.low < 0.0;
        if first_negative == (a + b * self.high < 0.0) {
            return (a * self.count + b * self.total).abs();
        }
        self.abs_sum_across_sign_change(a, b, first_negative)
    }

    /// [`Self::abs_sum`] when `a + b·m` changes sign between the lowest and highest mean.
    fn abs_sum_across_sign_change(&self, a: f64, b: f64, first_negative: bool) -> f64 {
        // The means on the first side are a prefix (rounding keeps `a + b·m` monotone in m), so
        // counting them finds where the sign changes. Counted rather than binary-searched: the
        // search's probes form a chain of dependent loads and compares, the count's comparisons
        // are independent and overlap.
        let j = self.sorted.iter().filter(|&&m| (a + b * m < 0.0) == first_negative).count();
        let head = self.prefix[j];
        // (Counts as u32: converting a usize to f64 takes a dozen instructions on x86-64.)
        let j = j as u32 as f64;
        (a * j + b * head).abs() + (a * (self.count - j) + b * (self.total - head)).abs()
    }
}

/// How far a velocity step of `dv` is from the unit step's response towards the reversal's:
/// 0 up to `from` (the actions' largest speed), 1 from twice it; `per_from` is `1 / from`.
#[inline]
fn blend(dv: f64, from: f64, per_from: f64) -> f64 {
    // Compared, not clamped: with no horizontal action (from = 0) a zero step stays 0, not NaN.
    let size = dv.abs();
    if size <= from { 0.0 } else { lesser((size - from) * per_from, 1.0) }
}

/// `a` blended towards `b` by `w`.
#[inline]
fn towards(a: f64, b: f64, w: f64) -> f64 {
    a + w * (b - a)
}

impl Dynamics {
    pub(crate) fn new(s: &Scenario) -> Self {
        let sr = &s.step_response;
        let n = validate_step_intervals(s.actions.duration, sr.dt).expect("validated scenario");
        let heading_mid = interval_means(&sr.heading, n);
        let heading_final = sr.heading[n];
        let velocity = VelocityResponse::new(&sr.velocity, n, &heading_mid, heading_final);
        let reversal = VelocityResponse::new(&sr.velocity_reversal, n, &heading_mid, heading_final);
        let spread = |r: &VelocityResponse| r.mid.iter().map(|m| m.abs().max((1.0 - m).abs())).fold(0.0, f64::max);
        let fold = |t: &[f64], f: fn(f64, f64) -> f64, init: f64| t.iter().copied().fold(init, f);
        let reversal_from = s.actions.list.iter().map(|a| a.forward.abs().max(a.lateral.abs())).fold(0.0, f64::max);
        Self {
            heading_moments: moments(&heading_mid, heading_final, |_| 1.0),
            velocity_mid_spread: spread(&velocity).max(spread(&reversal)),
            reversal_from,
            per_reversal_from: 1.0 / reversal_from,
            velocity,
            reversal,
            commands: s
                .actions
                .list
                .iter()
                .map(|a| {
                    let heading = a.heading_deg.to_radians();
                    Command { forward: a.forward, lateral: a.lateral, climb: a.climb, heading, heading_trig: heading.sin_cos() }
                })
                .collect(),
            duration: s.actions.duration,
            dt: sr.dt,
            heading_mid,
            altitude_end: sr.altitude[1..].to_vec(),
            heading_end: sr.heading[1..].to_vec(),
            heading_final,
            altitude_low: fold(&sr.altitude, f64::min, 0.0),
            altitude_high: fold(&sr.altitude, f64::max, 0.0),
            deviation_sd: s.motion.heading_deviation_sd_deg.to_radians(),
            deviation_limit: s.motion.heading_deviation_limit_deg.to_radians(),
        }
    }

    pub(crate) fn command(&self, action: ActionId) -> &Command {
        &self.commands[action]
    }

    /// The farthest an action flies horizontally at steady state (m).
    pub(crate) fn max_horizontal_step(&self) -> f64 {
        let speed = self.commands.iter().map(|c| c.forward.hypot(c.lateral)).fold(0.0, f64::max);
        (speed * self.duration).max(1e-9)
    }

    /// The fastest horizontal speed of the actions over their fastest climb or descent: what a
    /// metre of altitude costs in flight time, in metres flown level. Large when no action
    /// changes altitude.
    pub(crate) fn climb_time_ratio(&self) -> f64 {
        let climb = self.commands.iter().map(|c| c.climb.abs()).fold(0.0, f64::max);
        if climb > 0.0 { self.max_horizontal_step() / climb } else { 1e6 }
    }

    pub(crate) fn duration(&self) -> f64 {
        self.duration
    }

    /// σ_a of Section 4.4.
    #[inline]
    pub(crate) fn sample_deviation(&self, rng: &mut Rng) -> f64 {
        rng::truncated_normal(rng, self.deviation_sd, self.deviation_limit)
    }

    /// The altitudes the action passes through.
    #[inline]
    fn altitude_range(&self, z: f64, climb: f64) -> (f64, f64) {
        let (a, b) = (z + climb * self.altitude_low, z + climb * self.altitude_high);
        (lesser(lesser(a, b), z), greater(greater(a, b), z))
    }

    /// The blends ([`blend`]) of velocity steps forward and sideways.
    #[inline]
    fn blends(&self, dvf: f64, dvl: f64) -> (f64, f64) {
        (blend(dvf, self.reversal_from, self.per_reversal_from), blend(dvl, self.reversal_from, self.per_reversal_from))
    }

    /// A bound on the horizontal path length over the action, `Σ_k (|V_f,k| + |V_l,k|)·dt`.
    #[inline]
    pub(crate) fn path_length_bound(&self, vf0: f64, dvf: f64, vl0: f64, dvl: f64) -> f64 {
        self.blended_path_length_bound(vf0, dvf, vl0, dvl, self.blends(dvf, dvl))
    }

    /// [`Self::path_length_bound`] with the steps' blends known.
    #[inline]
    fn blended_path_length_bound(&self, vf0: f64, dvf: f64, vl0: f64, dvl: f64, (wf, wl): (f64, f64)) -> f64 {
        (self.abs_sum(vf0, dvf, wf) + self.abs_sum(vl0, dvl, wl)) * self.dt
    }

    /// `Σ_k |a + b·m_k|` over the interval means of the response to a step of `b`, blended by
    /// `w`: a blended response's sum is at most the blend of the two responses' sums.
    #[inline]
    fn abs_sum(&self, a: f64, b: f64, w: f64) -> f64 {
        let unit = self.velocity.abs_sum(a, b);
        if w == 0.0 { unit } else { towards(unit, self.reversal.abs_sum(a, b), w) }
    }

    /// The lowest and highest interval mean of the response to a step of `dv`.
    #[inline]
    fn mid_range(&self, dv: f64) -> (f64, f64) {
        let (u, r) = (&self.velocity, &self.reversal);
        if blend(dv, self.reversal_from, self.per_reversal_from) == 0.0 { (u.low, u.high) } else { (lesser(u.low, r.low), greater(u.high, r.high)) }
    }

    /// A box holding every position the action can reach whatever the heading does (for
    /// obstacle pre-selection when the heading turns far).
    fn swept_bounds(&self, s: &UavState, c: &Command, z_lo: f64, z_hi: f64) -> Aabb {
        // |v| over an interval is largest at an end of the range of the interval means.
        let peak = |v0: f64, v: f64| {
            let dv = v - v0;
            let (low, high) = self.mid_range(dv);
            (v0 + dv * low).abs().max((v0 + dv * high).abs())
        };
        let reach = (peak(s.forward_velocity, c.forward) + peak(s.lateral_velocity, c.lateral)) * self.duration;
        let [x, y, _] = s.position;
        Aabb::new([x - reach, y - reach, z_lo], [x + reach, y + reach, z_hi])
    }

    /// The flight of `action`: the state it ends in, what stopped it, and `(sin, cos)` of the end
    /// heading (which the sensors need).
    #[inline]
    pub(crate) fn fly(&self, s: &UavState, action: ActionId, deviation: f64, airspace: &Airspace, radius: f64) -> (UavState, Event, (f64, f64)) {
        let c = &self.commands[action];
        let turn = wrap_angle(c.heading - s.heading);
        let base = s.heading + deviation;
        let (dvf, dvl) = (c.forward - s.forward_velocity, c.lateral - s.lateral_velocity);
        let z0 = s.position[2];
        let (z_lo, z_hi) = self.altitude_range(z0, c.climb);
        let sweep = if turn.abs() < SMALL_TURN {
            let blends = self.blends(dvf, dvl);
            // The displacement is taken in the frame of the end heading, whose sine and cosine the
            // sensors need anyway: one rotation per step.
            let end = self.settled(s, c, base, turn, s.position, blends);
            let (sin_e, cos_e) = c.trig_near(end.heading);
            let [bx, by] = self.displacement(turn, (s.forward_velocity, dvf), (s.lateral_velocity, dvl), blends);
            let z = z0 + c.climb * self.altitude_end[self.altitude_end.len() - 1];
            let e = [s.position[0] + cos_e * bx - sin_e * by, s.position[1] + sin_e * bx + cos_e * by, z];
            // The interval ends form a polyline from the start to `e` no longer than the path
            // length L, so they lie in the ellipse with those foci and major axis L, within
            // b = √(L² − |chord|²) / 2 of the chord.
            let path = self.blended_path_length_bound(s.forward_velocity, dvf, s.lateral_velocity, dvl, blends);
            let b = 0.5 * (path * path - (bx * bx + by * by)).max(0.0).sqrt() + 1e-9;
            let (p0, p1) = (s.position, e);
            let sweep = Aabb::new([lesser(p0[0], p1[0]) - b, lesser(p0[1], p1[1]) - b, z_lo], [greater(p0[0], p1[0]) + b, greater(p0[1], p1[1]) + b, z_hi]);
            // The sweep's centre, known before b: the airspace's look-up need not wait for the
            // square root.
            let centre = [0.5 * (p0[0] + p1[0]), 0.5 * (p0[1] + p1[1]), 0.5 * (z_lo + z_hi)];
            if airspace.is_free(&sweep, radius, centre) {
                // Nothing to hit on the way: only the end point matters.
                return (UavState { position: e, ..end }, Event::None, (sin_e, cos_e));
            }
            sweep
        } else {
            self.swept_bounds(s, c, z_lo, z_hi)
        };
        let (obstacles, region) = (airspace.obstacles(), airspace.region());
        let nearby = Nearby::select(obstacles, &sweep, radius);
        self.fly_intervals(s, action, deviation, obstacles, radius, region, &nearby, !region.encloses(&sweep), None)
    }

    /// [`Dynamics::fly`], watched at every interval end before the last: the flight stops, with
    /// no event, at the first one where `watch` is true (the UAV's state there: position,
    /// heading and velocities of the step responses at that time).
    pub(crate) fn fly_watched(&self, s: &UavState, action: ActionId, deviation: f64, airspace: &Airspace, radius: f64, watch: &dyn Fn(&UavState, (f64, f64)) -> bool) -> (UavState, Event, (f64, f64)) {
        let c = &self.commands[action];
        let (z_lo, z_hi) = self.altitude_range(s.position[2], c.climb);
        let sweep = self.swept_bounds(s, c, z_lo, z_hi);
        let (obstacles, region) = (airspace.obstacles(), airspace.region());
        let nearby = Nearby::select(obstacles, &sweep, radius);
        self.fly_intervals(s, action, deviation, obstacles, radius, region, &nearby, !region.encloses(&sweep), Some(watch))
    }

    /// Cheap bounds of what `action` from `s` can reach: its horizontal path length and its
    /// highest altitude. Over an interval `|v₀ + (v* − v₀)·m| ≤ (|v₀| + |v*|)·max(|m|, |1 − m|)`.
    #[inline]
    pub(crate) fn reach(&self, s: &UavState, action: ActionId) -> (f64, f64) {
        let c = &self.commands[action];
        let speeds = s.forward_velocity.abs() + s.lateral_velocity.abs() + c.forward.abs() + c.lateral.abs();
        (speeds * self.velocity_mid_spread * self.duration, self.altitude_range(s.position[2], c.climb).1)
    }

    /// The flight interval by interval, testing `nearby` obstacles (and the region when
    /// `check_region`) at every interval end, and `watch` (see [`Dynamics::fly_watched`]).
    #[allow(clippy::too_many_arguments)]
    fn fly_intervals(&self, s: &UavState, action: ActionId, deviation: f64, obstacles: &[Aabb], radius: f64, region: &Aabb, nearby: &Nearby, check_region: bool, watch: Option<&dyn Fn(&UavState, (f64, f64)) -> bool>) -> (UavState, Event, (f64, f64)) {
        let c = &self.commands[action];
        let turn = wrap_angle(c.heading - s.heading);
        let base = s.heading + deviation;
        let (sin0, cos0) = c.trig_near(base);
        let r2 = radius * radius;
        let (dvf, dvl) = (c.forward - s.forward_velocity, c.lateral - s.lateral_velocity);
        let (wf, wl) = self.blends(dvf, dvl);
        let (unit, reversal) = (&self.velocity, &self.reversal);
        let z0 = s.position[2];
        let mut p = s.position;
        for k in 0..unit.mid.len() {
            let vf = s.forward_velocity + dvf * towards(unit.mid[k], reversal.mid[k], wf);
            let vl = s.lateral_velocity + dvl * towards(unit.mid[k], reversal.mid[k], wl);
            let (sin, cos) = rotated(sin0, cos0, base, turn * self.heading_mid[k]);
            let next = [p[0] + (cos * vf - sin * vl) * self.dt, p[1] + (sin * vf + cos * vl) * self.dt, z0 + c.climb * self.altitude_end[k]];
            let event = if nearby.any_hit(obstacles, |o| o.distance_squared(next) < r2) {
                Event::Collision
            } else if check_region && !region.contains(next) {
                Event::OutOfRegion
            } else {
                Event::None
            };
            if event != Event::None {
                let heading = base + turn * self.heading_mid[k];
                return (UavState { position: p, heading, forward_velocity: 0.0, lateral_velocity: 0.0, target: s.target, odometry: s.odometry }, event, c.trig_near(heading));
            }
            p = next;
            if let Some(watch) = watch
                && k + 1 < unit.mid.len()
            {
                let at = UavState {
                    position: p,
                    heading: base + turn * self.heading_end[k],
                    forward_velocity: s.forward_velocity + dvf * towards(unit.end[k], reversal.end[k], wf),
                    lateral_velocity: s.lateral_velocity + dvl * towards(unit.end[k], reversal.end[k], wl),
                    target: s.target,
                    odometry: s.odometry,
                };
                let trig = c.trig_near(at.heading);
                if watch(&at, trig) {
                    return (at, Event::None, trig);
                }
            }
        }
        let end = self.settled(s, c, base, turn, p, (wf, wl));
        (end, Event::None, c.trig_near(end.heading))
    }

    /// The state at the end of an uninterrupted action.
    #[inline]
    fn settled(&self, s: &UavState, c: &Command, base: f64, turn: f64, position: Vec3, (wf, wl): (f64, f64)) -> UavState {
        let (dvf, dvl) = (c.forward - s.forward_velocity, c.lateral - s.lateral_velocity);
        let last = |w: f64| towards(self.velocity.last, self.reversal.last, w);
        UavState {
            position,
            heading: base + turn * self.heading_final,
            forward_velocity: s.forward_velocity + dvf * last(wf),
            lateral_velocity: s.lateral_velocity + dvl * last(wl),
            target: s.target,
            odometry: s.odometry,
        }
    }

    /// The action's displacement in the frame of the end heading `Ψ₀ + σ_a + turn·h_final`, in
    /// closed form: `Σ_k R(turn·(h_k − h_final))·(v₀ + Δv·m_k)·dt` from the start velocities and
    /// steps `(v₀, Δv)` forward and sideways, with the cosines and sines expanded in Taylor
    /// series so that the sums over k become the precomputed moments (the means `m_k` of each
    /// axis's blend of the two responses, [`blend`]).
    #[inline]
    fn displacement(&self, turn: f64, (vf0, dvf): (f64, f64), (vl0, dvl): (f64, f64), (wf, wl): (f64, f64)) -> [f64; 2] {
        // Horner in turn²: the even coefficients give the cosine sums, the odd ones the sines.
        let t2 = turn * turn;
        // (Plain multiply-adds: `mul_add` is a library call on the baseline x86-64 target.)
        let even = |m: &[f64; MOMENTS]| (((m[8] * t2 + m[6]) * t2 + m[4]) * t2 + m[2]) * t2 + m[0];
        let odd = |m: &[f64; MOMENTS]| turn * ((((m[9] * t2 + m[7]) * t2 + m[5]) * t2 + m[3]) * t2 + m[1]);
        let (c0, s0) = (even(&self.heading_moments), odd(&self.heading_moments));
        let (c1, s1) = (even(&self.velocity.moments), odd(&self.velocity.moments));
        let ((cf, sf), (cl, sl)) = if wf == 0.0 && wl == 0.0 {
            ((c1, s1), (c1, s1))
        } else {
            let (c2, s2) = (even(&self.reversal.moments), odd(&self.reversal.moments));
            ((towards(c1, c2, wf), towards(s1, s2, wf)), (towards(c1, c2, wl), towards(s1, s2, wl)))
        };
        let forward = vf0 * c0 + dvf * cf - vl0 * s0 - dvl * sl;
        let lateral = vf0 * s0 + dvf * sf + vl0 * c0 + dvl * cl;
        [forward * self.dt, lateral * self.dt]
    }
}

/// `sin, cos` of `base + delta` given those of `base`: for small `delta` by the angle-addition
/// formula with Taylor series (error below 1e-10 for |delta| < 0.27), otherwise directly.
#[inline]
fn rotated(sin0: f64, cos0: f64, base: f64, delta: f64) -> (f64, f64) {
    if delta.abs() < SMALL_TURN * 1.1 {
        let d2 = delta * delta;
        let sd = delta * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0))));
        let cd = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0 + d2 * (1.0 / 40320.0))));
        (sin0 * cd + cos0 * sd, cos0 * cd - sin0 * sd)
    } else {
        (base + delta).sin_cos()
    }
}

/// The obstacles an action's swept volume can touch, chosen once per action so that the
/// per-interval collision test skips the rest. Allocation-free; falls back to all obstacles when
/// more than `NEARBY_CAPACITY` are close.
struct Nearby {
    indices: [u32; NEARBY_CAPACITY],
    count: usize,
    all: bool,
}

impl Nearby {
    #[inline]
    fn select(obstacles: &[Aabb], sweep: &Aabb, radius: f64) -> Self {
        let mut n = Nearby { indices: [0; NEARBY_CAPACITY], count: 0, all: false };
        // A box within `radius` of the sweep is a box meeting the sweep grown by `radius`.
        let reach = sweep.inflated(radius);
        for (i, o) in obstacles.iter().enumerate() {
            if o.intersects(&reach) {
                if n.count == NEARBY_CAPACITY {
                    n.all = true;
                    break;
                }
                n.indices[n.count] = i as u32;
                n.count += 1;
            }
        }
        n
    }

    #[inline]
    fn any_hit(&self, obstacles: &[Aabb], hit: impl Fn(&Aabb) -> bool) -> bool {
        if self.all {
            obstacles.iter().any(hit)
        } else {
            self.indices[..self.count].iter().any(|&i| hit(&obstacles[i as usize]))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_angle_rotation_matches_sin_cos() {
        for &base in &[0.0, 1.0, std::f64::consts::FRAC_PI_2, -2.5] {
            for i in -30..=30 {
                let delta = i as f64 * 0.009;
                let (s, c) = rotated(base.sin(), base.cos(), base, delta);
                let (es, ec) = (base + delta).sin_cos();
                assert!((s - es).abs() < 1e-10 && (c - ec).abs() < 1e-10, "base {base} delta {delta}");
            }
        }
    }

    /// The pre-selection and the closed form must never change a flight: compare with the
    /// interval-by-interval flight that tests every obstacle and the region at every interval.
    #[test]
    fn shortcuts_agree_with_the_exhaustive_flight() {
        use crate::scenario::builtin;
        for name in ["paper-five-obstacles", "paper-four-obstacles-tags"] {
            let sc = Scenario::from_toml(builtin(name).unwrap(), name).unwrap();
            let d = Dynamics::new(&sc);
            let boxes: Vec<Aabb> = sc.obstacles.iter().map(|o| o.aabb()).collect();
            let airspace = Airspace::new(sc.region, boxes.clone(), 0.5 * d.max_horizontal_step());
            let radius = sc.uav.collision_radius;
            let everything = Nearby { indices: [0; NEARBY_CAPACITY], count: 0, all: true };
            let mut rng = rng::seeded(17);
            let (mut events, mut total) = (0, 0);
            for _ in 0..20_000 {
                let u = |rng: &mut Rng, lo: f64, hi: f64| lo + (hi - lo) * rng::uniform(rng);
                let s = UavState {
                    position: [u(&mut rng, -0.2, 6.2), u(&mut rng, -3.2, 7.7), u(&mut rng, 0.2, 2.0)],
                    // Mostly near the reference (the closed form), sometimes far (turning flights).
                    heading: if rng::uniform(&mut rng) < 0.8 { u(&mut rng, 80.0, 100.0) } else { u(&mut rng, -180.0, 180.0) }.to_radians(),
                    forward_velocity: u(&mut rng, -0.7, 0.7),
                    lateral_velocity: u(&mut rng, -0.7, 0.7),
                    target: [0.0; 3],
                    odometry: Default::default(),
                };
                let action = rng::index(&mut rng, d.commands.len());
                let deviation = d.sample_deviation(&mut rng);
                let fast = d.fly(&s, action, deviation, &airspace, radius);
                let exhaustive = d.fly_intervals(&s, action, deviation, &boxes, radius, &sc.region, &everything, true, None);
                assert_eq!(fast.1, exhaustive.1, "{s:?} action {action}");
                for i in 0..3 {
                    assert!((fast.0.position[i] - exhaustive.0.position[i]).abs() < 1e-9, "{s:?} action {action}");
                }
                // The end heading's sine and cosine handed to the sensors.
                let (sin, cos) = fast.0.heading.sin_cos();
                assert!((fast.2.0 - sin).abs() < 1e-10 && (fast.2.1 - cos).abs() < 1e-10, "{s:?} action {action}");
                events += usize::from(fast.1 != Event::None);
                total += 1;
            }
            assert!(events > total / 20, "the sample must exercise collisions and exits: {events}");
        }
    }

    /// The closed-form sum of `|a + b·m_k|` against the sum term by term, across sign changes
    /// inside the means (overshoot included) and on both sides of them.
    #[test]
    fn closed_form_abs_sum_matches_the_direct_sum() {
        let sc = Scenario::from_toml(crate::scenario::builtin("paper-five-obstacles").unwrap(), "five").unwrap();
        let d = Dynamics::new(&sc);
        let mut rng = rng::seeded(5);
        let values = [-0.6, 0.0, 0.6];
        for i in 0..20_000 {
            let (a, b) = if i < 9 { (values[i / 3], values[i % 3] - values[i / 3]) } else { (rng::uniform(&mut rng) * 2.0 - 1.0, rng::uniform(&mut rng) * 4.0 - 2.0) };
            for r in [&d.velocity, &d.reversal] {
                let direct: f64 = r.mid.iter().map(|m| (a + b * m).abs()).sum();
                assert!((r.abs_sum(a, b) - direct).abs() < 1e-13, "a {a} b {b}: {} vs {direct}", r.abs_sum(a, b));
            }
        }
    }
}
