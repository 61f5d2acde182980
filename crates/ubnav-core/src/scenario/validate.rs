//! The checks a deserialised scenario must pass before a model is built from it. Each failure
//! is `(field, problem)`; the caller adds the source name.

use std::collections::HashSet;

use super::format::*;
use super::perception::*;
use crate::geometry::{Aabb, Vec3};
use crate::seconds::MAX_SECONDS;

type Check = Result<(), (String, String)>;

const AXES: [&str; 3] = ["x", "y", "z"];

fn fail<T>(field: impl Into<String>, problem: impl Into<String>) -> Result<T, (String, String)> {
    Err((field.into(), problem.into()))
}

fn finite(field: &str, v: f64) -> Check {
    if v.is_finite() { Ok(()) } else { fail(field, format!("must be a finite number, got {v}")) }
}

fn positive(field: &str, v: f64) -> Check {
    finite(field, v)?;
    if v > 0.0 { Ok(()) } else { fail(field, format!("must be positive, got {v}")) }
}

fn non_negative(field: &str, v: f64) -> Check {
    finite(field, v)?;
    if v >= 0.0 { Ok(()) } else { fail(field, format!("must not be negative, got {v}")) }
}

/// The deepest a simulation may go: past it a search would only spend its budget on one long
/// rollout.
const MAX_SEARCH_DEPTH: usize = 100_000;

/// A search needs a horizon: γ^d < ε gives one only for γ < 1, else `planner.max_depth` must.
fn search_horizon(s: &Scenario) -> Check {
    match s.planner.max_depth {
        Some(d) if d == 0 || d > MAX_SEARCH_DEPTH => {
            fail("planner.max_depth", format!("must be 1 to {MAX_SEARCH_DEPTH} steps, got {d}"))
        }
        None if s.rewards.discount >= 1.0 => fail(
            "planner.max_depth",
            "must be set when rewards.discount is 1: without discounting the search has no horizon of its own",
        ),
        _ => Ok(()),
    }
}

/// A time in seconds that a `Duration` (and a deadline from now) can hold: see [`MAX_SECONDS`].
fn seconds(field: &str, v: f64) -> Check {
    match crate::seconds::seconds_problem(v) {
        Some(problem) => fail(field, problem),
        None => Ok(()),
    }
}

fn at_most_a_day(field: &str, v: f64) -> Check {
    if v <= MAX_SECONDS { Ok(()) } else { fail(field, format!("must be at most {MAX_SECONDS} s (one day), got {v:?}")) }
}

fn within(field: &str, v: f64, lo: f64, hi: f64) -> Check {
    finite(field, v)?;
    if v > lo && v <= hi { Ok(()) } else { fail(field, format!("must be in ({lo}, {hi}], got {v}")) }
}

fn each(field: &str, v: &Vec3, rule: fn(&str, f64) -> Check) -> Check {
    for (axis, x) in AXES.iter().zip(v) {
        rule(&format!("{field}[{axis}]"), *x)?;
    }
    Ok(())
}

fn finite3(field: &str, v: &Vec3) -> Check {
    each(field, v, finite)
}

fn boxed(field: &str, b: &Aabb) -> Check {
    finite3(&format!("{field}.min"), &b.min)?;
    finite3(&format!("{field}.max"), &b.max)?;
    for i in 0..3 {
        if b.max[i] <= b.min[i] {
            return fail(
                format!("{field}.max"),
                format!("the box has a negative or zero size along {}: max {} <= min {}", AXES[i], b.max[i], b.min[i]),
            );
        }
    }
    Ok(())
}

/// Names (of the scenario, its obstacles and actions) identify things in messages and records:
/// a blank one identifies nothing.
fn named(field: &str, name: &str) -> Check {
    if name.trim().is_empty() { fail(field, "must not be empty or blank") } else { Ok(()) }
}

/// The largest rate of a loop or stream (`control.rate`, `runtime.rate`,
/// `mavlink.setpoint_rate`), Hz: ten times the paper's 100 Hz. Every tick is simulated or sent,
/// so a typo like `1e9` would otherwise make a mission that never ends.
pub const MAX_RATE: f64 = 1000.0;

/// The largest heading in files, degrees either way: a full turn each way. Beyond it a value is
/// a typo, and a huge one loses the angle's precision entirely.
pub const MAX_HEADING_DEG: f64 = 360.0;

/// The largest standard deviation of a heading, degrees: at 180° the heading is already spread
/// over the whole circle.
pub const MAX_HEADING_SD_DEG: f64 = 180.0;

/// The largest forward or lateral velocity reference of an action (m/s): beyond any multirotor
/// ubnav models (the AR.Drone 2.0 flies at most about 11 m/s).
pub const MAX_ACTION_SPEED: f64 = 30.0;

fn heading_deg(field: &str, v: f64) -> Check {
    finite(field, v)?;
    if v.abs() <= MAX_HEADING_DEG { Ok(()) } else { fail(field, format!("must be between -{MAX_HEADING_DEG} and {MAX_HEADING_DEG} degrees, got {v:?}")) }
}

fn heading_sd_deg(field: &str, v: f64) -> Check {
    non_negative(field, v)?;
    if v <= MAX_HEADING_SD_DEG { Ok(()) } else { fail(field, format!("must be at most {MAX_HEADING_SD_DEG} degrees (the whole circle), got {v:?}")) }
}

fn rate(field: &str, v: f64) -> Check {
    positive(field, v)?;
    if v <= MAX_RATE { Ok(()) } else { fail(field, format!("must be at most {MAX_RATE} Hz, got {v:?}")) }
}

/// A Gaussian spread around a point in the region: at most the region's size on each axis, so
/// that even around a point on the region's face a draw lands inside with probability about a
/// third per axis, and redrawing (up to 1000 times) finds one. A wider spread is flat over the
/// region anyway.
fn spread(field: &str, sd: &Vec3, region: &Aabb) -> Check {
    each(field, sd, non_negative)?;
    for i in 0..3 {
        let size = region.max[i] - region.min[i];
        if sd[i] > size {
            return fail(format!("{field}[{}]", AXES[i]), format!("must be at most the region's size along {} ({size} m), got {:?}", AXES[i], sd[i]));
        }
    }
    Ok(())
}

fn inside_region(field: &str, p: &Vec3, region: &Aabb) -> Check {
    if region.contains(*p) { Ok(()) } else { fail(field, format!("{p:?} lies outside the flying region {:?}..{:?}", region.min, region.max)) }
}

pub(super) fn check(s: &Scenario) -> Check {
    named("scenario.name", &s.scenario.name)?;
    boxed("region", &s.region)?;
    obstacles(s)?;
    uav(s)?;
    target(s)?;
    actions(s)?;
    step_response(s)?;
    observation(&s.observation)?;
    heading_sd_deg("motion.heading_deviation_sd_deg", s.motion.heading_deviation_sd_deg)?;
    within("motion.heading_deviation_limit_deg", s.motion.heading_deviation_limit_deg, 0.0, 180.0)?;
    let r = &s.rewards;
    for (field, v) in [("detection", r.detection), ("collision", r.collision), ("out_of_region", r.out_of_region), ("move", r.move_cost)] {
        finite(&format!("rewards.{field}"), v)?;
    }
    within("rewards.discount", r.discount, 0.0, 1.0)?;
    seconds("planner.planning_time", s.planner.planning_time)?;
    non_negative("planner.safety_margin", s.planner.safety_margin)?;
    non_negative("planner.rollout_clearance", s.planner.rollout_clearance)?;
    search_horizon(s)?;
    start_clear_for_the_planner(s)?;
    if let Some(problem) = crate::belief::particle_count_problem(s.planner.particles) {
        return fail("planner.particles", problem);
    }
    flight_system(s)?;
    perception(s)?;
    changes(s)
}

fn flight_system(s: &Scenario) -> Check {
    let v = &s.vehicle;
    within("vehicle.max_tilt_deg", v.max_tilt_deg, 0.0, 60.0)?;
    for (field, x) in [
        ("max_tilt_rate_deg", v.max_tilt_rate_deg),
        ("max_yaw_rate_deg", v.max_yaw_rate_deg),
        ("max_climb_rate", v.max_climb_rate),
        ("yaw_lag", v.yaw_lag),
        ("climb_lag", v.climb_lag),
        ("disturbance_tau", v.disturbance_tau),
    ] {
        positive(&format!("vehicle.{field}"), x)?;
    }
    for (field, x) in [("drag", v.drag), ("disturbance_sd", v.disturbance_sd), ("hover_time", v.hover_time)] {
        non_negative(&format!("vehicle.{field}"), x)?;
    }
    at_most_a_day("vehicle.hover_time", v.hover_time)?;
    let n = &s.sensors;
    for (field, x) in [
        ("velocity_sd", n.velocity_sd),
        ("velocity_bias_sd", n.velocity_bias_sd),
        ("altitude_sd", n.altitude_sd),
    ] {
        non_negative(&format!("sensors.{field}"), x)?;
    }
    heading_sd_deg("sensors.heading_sd_deg", n.heading_sd_deg)?;
    heading_sd_deg("sensors.heading_bias_sd_deg", n.heading_bias_sd_deg)?;
    rate("control.rate", s.control.rate)?;
    for (name, g) in [("velocity", &s.control.velocity), ("heading", &s.control.heading), ("altitude", &s.control.altitude)] {
        for (field, x) in [("kp", g.kp), ("ki", g.ki), ("kd", g.kd), ("integral_limit", g.integral_limit), ("derivative_filter", g.derivative_filter)] {
            non_negative(&format!("control.{name}.{field}"), x)?;
        }
        positive(&format!("control.{name}.output_limit"), g.output_limit)?;
    }
    let r = &s.runtime;
    rate("runtime.rate", r.rate)?;
    seconds("runtime.time_limit", r.time_limit)?;
    non_negative("runtime.planning_margin", r.planning_margin)?;
    if r.overrun_window == 0 {
        return fail("runtime.overrun_window", "must be at least 1 answer, got 0".to_owned());
    }
    if r.planning_margin >= s.actions.duration {
        return fail("runtime.planning_margin", format!("must be shorter than actions.duration ({} s), got {} s", s.actions.duration, r.planning_margin));
    }
    if r.record_particles > crate::belief::MAX_PARTICLES {
        return fail("runtime.record_particles", format!("must be at most {}, got {}", crate::belief::MAX_PARTICLES, r.record_particles));
    }
    for (field, rate) in [("runtime.rate", r.rate), ("control.rate", s.control.rate)] {
        if validate_step_intervals(s.actions.duration, 1.0 / rate).is_none() {
            return fail(field, format!("{rate} Hz must give a whole number of ticks per action of {} s", s.actions.duration));
        }
    }
    let f = &s.failsafe;
    seconds("failsafe.link_hold_after", f.link_hold_after)?;
    seconds("failsafe.link_land_after", f.link_land_after)?;
    if f.link_land_after <= f.link_hold_after {
        return fail("failsafe.link_land_after", format!("must be longer than failsafe.link_hold_after ({} s), got {}", f.link_hold_after, f.link_land_after));
    }
    non_negative("failsafe.geofence_margin", f.geofence_margin)?;
    non_negative("sensors.position_correlation_time", s.sensors.position_correlation_time)?;
    if let Some(sd) = s.sensors.position_sd {
        position_sd(sd, f.geofence_margin, s.planner.odometry_model)?;
    }
    mavlink(&s.mavlink)?;
    telemetry_timeout(s.mavlink.telemetry_timeout, f.link_hold_after)
}

/// A stale velocity must be dropped before the link hold starts (else the hold carries the
/// estimate on at the last speed) and not before a few readings of the 50 Hz telemetry
/// could have arrived.
fn telemetry_timeout(timeout: f64, link_hold_after: f64) -> Check {
    if timeout < 0.05 || timeout >= link_hold_after {
        return fail("mavlink.telemetry_timeout", format!("must be at least 0.05 s (the telemetry comes at 50 Hz) and shorter than failsafe.link_hold_after ({link_hold_after} s), got {timeout}"));
    }
    Ok(())
}

fn mavlink(m: &Mavlink) -> Check {
    finite("mavlink.setpoint_rate", m.setpoint_rate)?;
    if m.setpoint_rate < 20.0 {
        return fail("mavlink.setpoint_rate", format!("must be at least 20 Hz (autopilots drop out of offboard control on slower streams), got {}", m.setpoint_rate));
    }
    rate("mavlink.setpoint_rate", m.setpoint_rate)?;
    for (field, x) in [("heartbeat_timeout", m.heartbeat_timeout), ("command_timeout", m.command_timeout), ("stream_before_mode", m.stream_before_mode), ("takeoff_timeout", m.takeoff_timeout), ("ready_timeout", m.ready_timeout), ("takeoff_settle", m.takeoff_settle), ("telemetry_timeout", m.telemetry_timeout)] {
        seconds(&format!("mavlink.{field}"), x)?;
    }
    for (field, x) in [("takeoff_tolerance", m.takeoff_tolerance), ("climb_thrust", m.climb_thrust), ("ardupilot_climb_up", m.ardupilot_climb_up), ("ardupilot_climb_down", m.ardupilot_climb_down)] {
        positive(&format!("mavlink.{field}"), x)?;
    }
    within("mavlink.hover_thrust", m.hover_thrust, 0.0, 1.0)?;
    finite("mavlink.drag_feedforward", m.drag_feedforward)?;
    if !(0.0..=10.0).contains(&m.drag_feedforward) {
        return fail("mavlink.drag_feedforward", format!("must be in [0, 10] (1/s: drag per unit mass), got {}", m.drag_feedforward));
    }
    if m.drag_feedforward > 0.0 && m.command == CommandPath::Rates {
        return fail("mavlink.drag_feedforward", "applies to command = \"velocity\" only (the rates path sends no velocity)".to_owned());
    }
    if let Some(o) = &m.origin {
        each("mavlink.origin", o, finite)?;
    }
    if let Some([latitude, longitude, altitude]) = m.gps_origin {
        if !(-90.0..=90.0).contains(&latitude) || !(-180.0..=180.0).contains(&longitude) || !altitude.is_finite() || altitude.abs() > 1e5 {
            return fail("mavlink.gps_origin", format!("must be [latitude -90..90, longitude -180..180 (degrees), altitude (m, within 100 km)], got [{latitude}, {longitude}, {altitude}]"));
        }
    }
    Ok(())
}

/// The changes must apply, in time order, to the scenario as it is then.
fn changes(s: &Scenario) -> Check {
    let mut order: Vec<usize> = (0..s.changes.len()).collect();
    for &i in &order {
        non_negative(&format!("changes[{i}].time"), s.changes[i].time)?;
    }
    order.sort_by(|&a, &b| s.changes[a].time.total_cmp(&s.changes[b].time));
    let mut world = s.clone();
    // The latest target_prior's mean: the prior's centre before any is the true target's.
    let mut prior_mean = None;
    for i in order {
        let c = &s.changes[i];
        let name_field = |(field, problem): (String, String)| (format!("changes[{i}]{}", if field.is_empty() { String::new() } else { format!(".{field}") }), problem);
        apply_change(&mut world, &c.change).map_err(name_field)?;
        if let Change::TargetPrior { mean, .. } = &c.change {
            prior_mean = Some(*mean);
        }
        still_possible(&world, c, prior_mean).map_err(name_field)?;
    }
    Ok(())
}

/// What a change must leave possible, as far as it is known before the flight: the UAV clear of
/// the obstacles while it is still at `uav.start` (a change at time 0 applies before the first
/// action), every target location outside them, and a prior without spread centred outside them.
/// The error's field is relative to the change, as in [`apply_change`].
fn still_possible(world: &Scenario, c: &ScheduledChange, prior_mean: Option<Vec3>) -> Check {
    if c.time <= 1e-9
        && let Some(o) = obstacle_at_start(world, world.uav.collision_radius)
    {
        return fail("", format!("obstacle `{}` covers uav.start {:?} (or comes within the collision radius {} m of it) before the first action", o.name, world.uav.start, world.uav.collision_radius));
    }
    for (j, p) in world.target.locations.iter().enumerate() {
        target_location(world, &format!("target.locations[{j}]"), p).map_err(|(field, problem)| (String::new(), format!("leaves {field} {problem}")))?;
    }
    if let Some(mean) = prior_mean
        && world.target.sd == [0.0; 3]
        && let Some(o) = world.obstacles.iter().find(|o| o.aabb().inflated(-1e-9).contains(mean))
    {
        let field = if matches!(c.change, Change::TargetPrior { .. }) { "mean" } else { "" };
        return fail(field, format!("the target prior, without spread, is centred at {mean:?} inside obstacle `{}`: the target cannot be there", o.name));
    }
    Ok(())
}

/// An obstacle the UAV at `uav.start`, a sphere of `radius`, is inside or touches.
fn obstacle_at_start(s: &Scenario, radius: f64) -> Option<&Obstacle> {
    s.obstacles.iter().find(|o| o.aabb().distance_squared(s.uav.start) < radius * radius)
}

/// Applies `change` to the scenario's obstacles or target prior and checks the result. The
/// error's field is relative to the change (`min`, `tags[0].center`, `` for the whole change).
pub(crate) fn apply_change(s: &mut Scenario, change: &Change) -> Check {
    let find = |s: &Scenario, name: &str| s.obstacles.iter().position(|o| o.name == name);
    let mut next = s.clone();
    match change {
        Change::AddObstacle { name, min, max, tags } => {
            if find(s, name).is_some() {
                return fail("name", format!("an obstacle is already called `{name}`"));
            }
            next.obstacles.push(Obstacle { name: name.clone(), min: *min, max: *max, tags: tags.clone() });
        }
        Change::MoveObstacle { name, min, max } => {
            let Some(i) = find(s, name) else { return fail("name", format!("there is no obstacle `{name}`")) };
            let o = &mut next.obstacles[i];
            let offset: Vec3 = std::array::from_fn(|k| min[k] - o.min[k]);
            let moved = Aabb::new(*min, *max);
            for t in &mut o.tags {
                if let Some(c) = &mut t.center {
                    let (axis, at_max) = t.face.axis();
                    for k in 0..3 {
                        c[k] += offset[k];
                    }
                    c[axis] = if at_max { moved.max[axis] } else { moved.min[axis] };
                }
            }
            (o.min, o.max) = (*min, *max);
        }
        Change::RemoveObstacle { name } => {
            let Some(i) = find(s, name) else { return fail("name", format!("there is no obstacle `{name}`")) };
            next.obstacles.remove(i);
        }
        Change::SetTags { obstacle, tags } => {
            let Some(i) = find(s, obstacle) else { return fail("obstacle", format!("there is no obstacle `{obstacle}`")) };
            next.obstacles[i].tags = tags.clone();
        }
        Change::TargetPrior { mean, sd } => {
            finite3("mean", mean)?;
            inside_region("mean", mean, &s.region)?;
            if let Some(sd) = sd {
                spread("sd", sd, &s.region)?;
                next.target.sd = *sd;
            }
            // As for target.locations; with a vertical spread, draws below the top can be seen.
            if mean[2] >= s.region.max[2] && next.target.sd[2] == 0.0 {
                return fail("mean", format!("{mean:?} is at the flying region's top (z = {}) without vertical spread: the downward camera, below the UAV, can never see it", s.region.max[2]));
            }
        }
    }
    if let Err((field, problem)) = obstacles(&next) {
        // Report against the change, not the changed list.
        let field = field.split_once('.').map_or(String::new(), |(_, rest)| rest.to_owned());
        return Err((field, problem));
    }
    *s = next;
    Ok(())
}

fn obstacles(s: &Scenario) -> Check {
    let mut names = HashSet::new();
    let mut tag_ids = HashSet::new();
    for (i, o) in s.obstacles.iter().enumerate() {
        let field = format!("obstacles[{i}]");
        named(&format!("{field}.name"), &o.name)?;
        if !names.insert(o.name.as_str()) {
            return fail(format!("{field}.name"), format!("`{}` names two obstacles", o.name));
        }
        let b = o.aabb();
        boxed(&field, &b)?;
        if !s.region.encloses(&b) {
            return fail(&field, format!("obstacle `{}` {:?}..{:?} is not inside the flying region", o.name, b.min, b.max));
        }
        for (j, tag) in o.tags.iter().enumerate() {
            let tfield = format!("{field}.tags[{j}]");
            if !tag_ids.insert(tag.id) {
                return fail(format!("{tfield}.id"), format!("tag id {} is used twice", tag.id));
            }
            if let Some(size) = tag.size {
                positive(&format!("{tfield}.size"), size)?;
            }
            if let Some(d) = &tag.dictionary {
                marker_in(&format!("{tfield}.dictionary"), d, tag.id)?;
            }
            if let Some(c) = tag.center {
                finite3(&format!("{tfield}.center"), &c)?;
                if !on_face(&b, tag.face, c) {
                    return fail(format!("{tfield}.center"), format!("{c:?} is not on the {} face of obstacle `{}`", tag.face.name(), o.name));
                }
            }
        }
    }
    Ok(())
}

/// Dictionary `name` exists and holds marker `id`.
fn marker_in(field: &str, name: &str, id: u32) -> Check {
    let size = dictionary_size(name).or_else(|problem| fail(field, problem))?;
    if id < size { Ok(()) } else { fail(field, format!("{name} holds markers 0 to {}, not id {id}", size - 1)) }
}

/// The largest image side (pixels) a camera may have.
pub const MAX_RESOLUTION: u32 = 16384;

fn perception(s: &Scenario) -> Check {
    let p = &s.perception;
    positive("perception.tag_size", p.tag_size)?;
    dictionary_size(&p.dictionary).or_else(|problem| fail("perception.dictionary", problem))?;
    positive("perception.fix_heading_sd_deg", p.fix_heading_sd_deg)?;
    heading_sd_deg("perception.fix_heading_sd_deg", p.fix_heading_sd_deg)?;
    for (i, o) in s.obstacles.iter().enumerate() {
        for (j, tag) in o.tags.iter().enumerate() {
            if tag.dictionary.is_none() {
                marker_in(&format!("obstacles[{i}].tags[{j}].id"), &p.dictionary, tag.id)?;
            }
        }
    }
    let t = &p.target;
    positive("perception.target.size", t.size)?;
    within("perception.target.colour_tolerance", t.colour_tolerance, 0.0, 442.0)?;
    if t.kind == TargetKind::Marker {
        marker_in("perception.target.marker_id", &p.dictionary, t.marker_id)?;
        let same_dictionary = |tag: &&Tag| tag.dictionary.as_deref().is_none_or(|d| d == p.dictionary);
        if s.obstacles.iter().flat_map(|o| &o.tags).filter(same_dictionary).any(|tag| tag.id == t.marker_id) {
            return fail("perception.target.marker_id", format!("{} is also an AR tag's id in {}: the target would be read as a tag", t.marker_id, p.dictionary));
        }
    }
    for (name, c) in [("front_camera", &p.front_camera), ("down_camera", &p.down_camera)] {
        let field = |key: &str| format!("perception.{name}.{key}");
        if !c.calibration.is_empty() && !std::path::Path::new(&c.calibration).is_file() {
            return fail(field("calibration"), format!("no such file `{}` (a relative path is taken from the scenario file's directory)", c.calibration));
        }
        each(&field("position"), &c.position, finite)?;
        heading_deg(&field("yaw_deg"), c.yaw_deg)?;
        if !(c.pitch_deg.is_finite() && c.pitch_deg.abs() <= 90.0) {
            return fail(field("pitch_deg"), format!("must be between -90 and 90 degrees, got {}", c.pitch_deg));
        }
        for (k, v) in c.resolution.iter().enumerate() {
            if *v < 16 || *v > MAX_RESOLUTION {
                return fail(format!("{}[{k}]", field("resolution")), format!("must be between 16 and {MAX_RESOLUTION} pixels, got {v}"));
            }
        }
        rate(&field("rate"), c.rate)?;
    }
    let r = &p.render;
    non_negative("perception.render.noise_sd", r.noise_sd)?;
    non_negative("perception.render.blur_sd", r.blur_sd)?;
    positive("perception.render.exposure", r.exposure)?;
    non_negative("perception.render.exposure_sd", r.exposure_sd)
}

fn on_face(b: &Aabb, face: Face, p: Vec3) -> bool {
    const TOL: f64 = 1e-6;
    let (axis, at_max) = face.axis();
    let plane = if at_max { b.max[axis] } else { b.min[axis] };
    (p[axis] - plane).abs() <= TOL && b.inflated(TOL).contains(p)
}

fn uav(s: &Scenario) -> Check {
    let u = &s.uav;
    finite3("uav.start", &u.start)?;
    spread("uav.start_sd", &u.start_sd, &s.region)?;
    heading_deg("uav.heading_deg", u.heading_deg)?;
    heading_sd_deg("uav.heading_sd_deg", u.heading_sd_deg)?;
    positive("uav.collision_radius", u.collision_radius)?;
    inside_region("uav.start", &u.start, &s.region)?;
    // The model takes the UAV for a sphere: one that sticks out through a face of the region
    // is already touching the floor, a wall or the ceiling.
    if !s.region.inflated(-u.collision_radius).contains(u.start) {
        return fail("uav.start", format!("{:?} is within the collision radius {} m of the flying region's faces {:?}..{:?}", u.start, u.collision_radius, s.region.min, s.region.max));
    }
    if let Some(o) = obstacle_at_start(s, u.collision_radius) {
        return fail("uav.start", format!("{:?} is inside obstacle `{}` or within the collision radius {} m of it", u.start, o.name, u.collision_radius));
    }
    Ok(())
}

fn target(s: &Scenario) -> Check {
    if s.target.locations.is_empty() {
        return fail("target.locations", "must list at least one target location");
    }
    for (i, p) in s.target.locations.iter().enumerate() {
        target_location(s, &format!("target.locations[{i}]"), p)?;
    }
    spread("target.sd", &s.target.sd, &s.region)
}

/// The planner's model grows the UAV by `planner.safety_margin`, and its initial belief is drawn
/// clear of the obstacles with that radius: the grown UAV at `uav.start` must be clear already.
fn start_clear_for_the_planner(s: &Scenario) -> Check {
    match obstacle_at_start(s, s.uav.collision_radius + s.planner.safety_margin) {
        Some(o) => fail("planner.safety_margin", format!("{} m grows the UAV (collision radius {} m) into obstacle `{}` at uav.start {:?}: the planner's UAV cannot start there", s.planner.safety_margin, s.uav.collision_radius, o.name, s.uav.start)),
        None => Ok(()),
    }
}

/// A place the target can be: finite, in the flying region and not inside an obstacle. The
/// scenario's `target.locations` and a target given for a mission (`--target`, a model's
/// `target`) are checked alike.
pub(crate) fn target_location(s: &Scenario, field: &str, p: &Vec3) -> Check {
    finite3(field, p)?;
    inside_region(field, p, &s.region)?;
    if let Some(o) = s.obstacles.iter().find(|o| o.aabb().inflated(-1e-9).contains(*p)) {
        return fail(field, format!("{p:?} is inside obstacle `{}`", o.name));
    }
    // The downward camera sees only what is below the UAV, and the UAV stays in the region.
    if p[2] >= s.region.max[2] {
        return fail(field, format!("{p:?} is at the flying region's top (z = {}): the downward camera, below the UAV, can never see it", s.region.max[2]));
    }
    Ok(())
}

fn actions(s: &Scenario) -> Check {
    seconds("actions.duration", s.actions.duration)?;
    if s.actions.list.is_empty() {
        return fail("actions.list", "must define at least one action");
    }
    let mut names = HashSet::new();
    for (i, a) in s.actions.list.iter().enumerate() {
        let field = format!("actions.list[{i}]");
        named(&format!("{field}.name"), &a.name)?;
        if !names.insert(a.name.as_str()) {
            return fail(format!("{field}.name"), format!("`{}` names two actions", a.name));
        }
        for (key, v) in [("forward", a.forward), ("lateral", a.lateral)] {
            finite(&format!("{field}.{key}"), v)?;
            if v.abs() > MAX_ACTION_SPEED {
                return fail(format!("{field}.{key}"), format!("must be between -{MAX_ACTION_SPEED} and {MAX_ACTION_SPEED} m/s, got {v:?}"));
            }
        }
        finite(&format!("{field}.climb"), a.climb)?;
        // A larger altitude change leaves the region whatever the start.
        let height = s.region.max[2] - s.region.min[2];
        if a.climb.abs() > height {
            return fail(format!("{field}.climb"), format!("must be at most the region's height ({height} m) either way, got {:?}", a.climb));
        }
        heading_deg(&format!("{field}.heading_deg"), a.heading_deg)?;
    }
    Ok(())
}

/// The tables sample one action from the command change to its end: `duration / dt` intervals.
/// A position fix holds the estimate in every reading and the geofence acts on the estimate:
/// within a third of the margin, the fix's noise alone (3 sd) does not land the vehicle. Only
/// the drift model's belief has an error to place by a fix.
fn position_sd(sd: f64, geofence_margin: f64, odometry: OdometryModel) -> Check {
    finite("sensors.position_sd", sd)?;
    if !(sd > 0.0 && 3.0 * sd <= geofence_margin) {
        return fail("sensors.position_sd", format!("must be > 0 and at most a third of failsafe.geofence_margin ({geofence_margin} m), so that the fix's noise alone does not cross the geofence, got {sd}"));
    }
    if odometry != OdometryModel::Drift {
        return fail("sensors.position_sd", "needs planner.odometry_model = \"drift\" (the paper's independent-error model has no dead-reckoning error for a fix to reset)".to_owned());
    }
    Ok(())
}

pub(crate) fn validate_step_intervals(duration: f64, dt: f64) -> Option<usize> {
    let n = (duration / dt).round();
    ((n * dt - duration).abs() <= 1e-9 * duration.max(1.0) && n >= 1.0).then_some(n as usize)
}

fn step_response(s: &Scenario) -> Check {
    let sr = &s.step_response;
    positive("step_response.dt", sr.dt)?;
    let Some(n) = validate_step_intervals(s.actions.duration, sr.dt) else {
        return fail("step_response.dt", format!("must divide the action duration {} s into whole steps, got {}", s.actions.duration, sr.dt));
    };
    for (key, table) in [("velocity", &sr.velocity), ("velocity_reversal", &sr.velocity_reversal), ("heading", &sr.heading), ("altitude", &sr.altitude)] {
        let field = format!("step_response.{key}");
        if table.len() != n + 1 {
            return fail(field, format!("must have {} values (one every dt = {} s from 0 to the action duration {} s), got {}", n + 1, sr.dt, s.actions.duration, table.len()));
        }
        for (k, v) in table.iter().enumerate() {
            finite(&format!("{field}[{k}]"), *v)?;
        }
        if table[0] != 0.0 {
            return fail(format!("{field}[0]"), format!("a normalised step response starts at 0, got {}", table[0]));
        }
        let last = table[n];
        if (last - 1.0).abs() > 0.02 {
            return fail(format!("{field}[{n}]"), format!("the response must settle (within 2% of 1) by the end of the action, got {last}"));
        }
    }
    Ok(())
}

fn observation(o: &Observation) -> Check {
    each("observation.cell_size", &o.cell_size, positive)?;
    each("observation.odometry_sd", &o.odometry_sd, non_negative)?;
    each("observation.tag_sd", &o.tag_sd, non_negative)?;
    non_negative("observation.prediction_sd", o.prediction_sd)?;
    let f = &o.front_camera;
    positive("observation.front_camera.range", f.range)?;
    within("observation.front_camera.horizontal_fov_deg", f.horizontal_fov_deg, 0.0, 180.0)?;
    within("observation.front_camera.vertical_fov_deg", f.vertical_fov_deg, 0.0, 180.0)?;
    within("observation.front_camera.max_incidence_deg", f.max_incidence_deg, 0.0, 90.0)?;
    let d = &o.down_camera;
    positive("observation.down_camera.alpha_w", d.alpha_w)?;
    positive("observation.down_camera.alpha_h", d.alpha_h)?;
    finite("observation.down_camera.alpha_s", d.alpha_s)?;
    for (k, c) in d.image_cells.iter().enumerate() {
        if *c == 0 || *c > 1000 {
            return fail(format!("observation.down_camera.image_cells[{k}]"), format!("must be between 1 and 1000, got {c}"));
        }
    }
    Ok(())
}
