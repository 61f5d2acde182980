//! Changes of the UAV's environment during a mission, and what they do to stored states (the
//! model's [`crate::changes::ChangeableModel`], for the solvers' policy revision).
//!
//! A change ([`UavChange`], the scenario file's `[[changes]]` entries) adds, moves or removes an
//! obstacle, replaces an obstacle's AR tags, or moves the target prior. The model applies it to
//! its scenario and rebuilds itself; the states it affects are found by their *spatial key*, the
//! UAV's position and the target's, `[x_a, y_a, z_a, x_t, y_t, z_t]`:
//!
//! - a state whose UAV now touches a new obstacle, or whose target is inside one, is no longer
//!   possible (`DELETED`);
//! - a state from which some action's flight may touch an obstacle that appeared or disappeared
//!   has a changed transition (`TRANSITION`, which includes the collision reward): the test is
//!   the state's own swept box, from its velocities and the step responses, against the box;
//! - a state within the front camera's range of a tag that appeared, disappeared or moved, or of
//!   a tag whose line of sight crosses an obstacle that appeared or disappeared, may be observed
//!   differently on arrival (`OBSERVATION`);
//! - a new target prior redraws the target of every particle (the UAV part is kept).
//!
//! The coarse regions for the spatial index are boxes around the changed geometry, grown by the
//! largest distance one action can fly (plus the collision radius) or by the camera range.

use crate::error::{ModelError, ScenarioError};
use crate::geometry::{Aabb, Vec3};
use crate::rng::{self, Rng};
use crate::scenario::{self, Scenario};
use crate::changes::{AffectedRegion, ChangeFlags, ChangeImpact, ChangeableModel};

use crate::geometry::wrap_angle;
use super::{Event, UavModel, UavObservation, UavState};
use crate::pomdp::{ActionId, Pomdp};

/// A change of the UAV's environment (the scenario format's `[[changes]]` entry without its time).
pub type UavChange = scenario::Change;

/// The spatial key of a UAV state: the UAV's position, then the target's.
pub type UavKey = [f64; 6];

/// Bound standing for "anywhere" on the axes a region does not restrict.
const FAR: f64 = 1e9;

/// The geometry a change touched, kept by the model for the exact tests of [`ChangeableModel::refine`].
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Context {
    /// Obstacles that appeared (new, or moved there).
    added: Vec<Aabb>,
    /// Obstacles that disappeared (removed, or moved away).
    removed: Vec<Aabb>,
    /// Centres of tags that appeared, disappeared or moved.
    changed_tags: Vec<Vec3>,
    /// Centres of all tags before and after the change (for line-of-sight tests).
    all_tags: Vec<Vec3>,
}

/// `(id, centre)` of every tag of the scenario.
fn tags(s: &Scenario) -> Vec<(u32, Vec3)> {
    s.obstacles
        .iter()
        .flat_map(|o| {
            let b = o.aabb();
            o.tags.iter().map(move |t| {
                let centre = t.center.unwrap_or_else(|| {
                    let mut c: Vec3 = std::array::from_fn(|i| 0.5 * (b.min[i] + b.max[i]));
                    let (axis, at_max) = t.face.axis();
                    c[axis] = if at_max { b.max[axis] } else { b.min[axis] };
                    c
                });
                (t.id, centre)
            })
        })
        .collect()
}

fn boxes(s: &Scenario) -> Vec<(String, Aabb)> {
    s.obstacles.iter().map(|o| (o.name.clone(), o.aabb())).collect()
}

/// The extremes `(low, high)` of a step-response table.
fn extremes(table: &[f64]) -> (f64, f64) {
    table.iter().fold((0.0_f64, 1.0_f64), |(lo, hi), &v| (lo.min(v), hi.max(v)))
}

impl UavModel {
    /// Applies `change` to the model (its obstacles, tags or target prior) and says which
    /// states it affects. An invalid change (an unknown obstacle, a box outside the region, a
    /// duplicate tag id, …) leaves the model as it was.
    pub fn change(&mut self, change: &UavChange) -> Result<ChangeImpact<UavKey>, ScenarioError> {
        let mut next = self.scenario.clone();
        scenario::apply_change(&mut next, change)
            .map_err(|(field, problem)| ScenarioError::new(&format!("change of {}", self.name), if field.is_empty() { "(change)".into() } else { field }, problem))?;
        let target = match change {
            UavChange::TargetPrior { mean, .. } => *mean,
            _ => self.target_mean,
        };
        let mut model = UavModel::centred_on(&next, target)?;
        // A planning model keeps its safety margin (`for_planning`), the world its true radius.
        model.collision_radius = self.collision_radius;
        if self.has_geodesic() {
            // The route may have changed: the guide is built again now, not mid-search.
            model.geodesic();
        }
        let (old_boxes, new_boxes) = (boxes(&self.scenario), boxes(&next));
        let (old_tags, new_tags) = (tags(&self.scenario), tags(&next));
        let context = Context {
            added: new_boxes.iter().filter(|b| !old_boxes.contains(b)).map(|b| b.1).collect(),
            removed: old_boxes.iter().filter(|b| !new_boxes.contains(b)).map(|b| b.1).collect(),
            changed_tags: old_tags.iter().filter(|t| !new_tags.contains(t)).chain(new_tags.iter().filter(|t| !old_tags.contains(t))).map(|t| t.1).collect(),
            all_tags: old_tags.iter().chain(&new_tags).map(|t| t.1).collect(),
        };
        let mut impact = ChangeImpact { regions: Vec::new(), remap: matches!(change, UavChange::TargetPrior { .. }) };
        let uav = |b: &Aabb, grow_xy: f64, grow_z: f64, flags| AffectedRegion {
            min: [b.min[0] - grow_xy, b.min[1] - grow_xy, b.min[2] - grow_z, -FAR, -FAR, -FAR],
            max: [b.max[0] + grow_xy, b.max[1] + grow_xy, b.max[2] + grow_z, FAR, FAR, FAR],
            flags,
        };
        let (reach_xy, reach_z) = model.reach();
        let (r, range) = (model.collision_radius, model.scenario.observation.front_camera.range);
        let any_tag_near = |b: &Aabb| context.all_tags.iter().any(|&c| b.distance_squared(c) <= range * range);
        for b in &context.added {
            impact.regions.push(uav(b, r, r, ChangeFlags::DELETED));
            impact.regions.push(AffectedRegion { min: [-FAR, -FAR, -FAR, b.min[0], b.min[1], b.min[2]], max: [FAR, FAR, FAR, b.max[0], b.max[1], b.max[2]], flags: ChangeFlags::DELETED });
        }
        for b in context.added.iter().chain(&context.removed) {
            impact.regions.push(uav(b, reach_xy + r, reach_z + r, ChangeFlags::TRANSITION));
            if any_tag_near(b) {
                impact.regions.push(uav(b, range, range, ChangeFlags::OBSERVATION));
            }
        }
        for &c in &context.changed_tags {
            impact.regions.push(uav(&Aabb::new(c, c), range, range, ChangeFlags::OBSERVATION));
        }
        model.change = Some(context);
        *self = model;
        Ok(impact)
    }

    /// The length of the horizontal path of one action from body velocities `(vf0, vl0)` to the
    /// command `c`, bounded as `Σ_k (|V_f,k| + |V_l,k|)·dt` over the action's step-response
    /// intervals (the L1 length over the body axes, so also a bound on the Euclidean distance
    /// flown); the flight's own bound, in closed form.
    fn path_bound(&self, vf0: f64, vl0: f64, c: &scenario::ActionSpec) -> f64 {
        self.dynamics.path_length_bound(vf0, c.forward - vf0, vl0, c.lateral - vl0)
    }

    /// The altitude range an action from altitude 0 can pass through, over all commands.
    fn climb_range(&self) -> (f64, f64) {
        let (z_lo, z_hi) = extremes(&self.scenario.step_response.altitude);
        self.scenario.actions.list.iter().flat_map(|c| [c.climb * z_lo, c.climb * z_hi]).fold((0.0, 0.0), |(lo, hi), z| (f64::min(lo, z), f64::max(hi, z)))
    }

    /// Bounds on the distance one action can fly from any state: horizontal and vertical.
    pub fn reach(&self) -> (f64, f64) {
        let sr = &self.scenario.step_response;
        // Over both velocity responses (a step's is a blend of them).
        let finals = [&sr.velocity, &sr.velocity_reversal].map(|t| *t.last().unwrap_or(&1.0));
        let (a, b) = finals.iter().fold((0.0, 0.0), |(a, b): (f64, f64), f| (a.max((1.0 - f).abs()), b.max(f.abs())));
        let commands = &self.scenario.actions.list;
        // Settled velocities satisfy |v'| ≤ a|v| + b·v_cmd, so |v| ≤ b·v_cmd / (1 − a) per axis.
        let settled = |speed: fn(&scenario::ActionSpec) -> f64| {
            let v = commands.iter().map(|c| speed(c).abs()).fold(0.0, f64::max);
            if a < 1.0 { b * v / (1.0 - a) } else { f64::INFINITY }
        };
        let (vf, vl) = (settled(|c| c.forward), settled(|c| c.lateral));
        // The bound is convex in the start velocities: its maximum is at their extremes.
        let mut horizontal: f64 = 0.0;
        for c in commands {
            for (f0, l0) in [(vf, vl), (vf, -vl), (-vf, vl), (-vf, -vl)] {
                horizontal = horizontal.max(self.path_bound(f0, l0, c));
            }
        }
        let (down, up) = self.climb_range();
        (horizontal, up.max(-down))
    }

    /// The box holding every position an action from `s` can pass through.
    fn swept(&self, s: &UavState) -> Aabb {
        let reach = self.scenario.actions.list.iter().map(|c| self.path_bound(s.forward_velocity, s.lateral_velocity, c)).fold(0.0, f64::max);
        let (down, up) = self.climb_range();
        let [x, y, z] = s.position;
        Aabb::new([x - reach, y - reach, z + down], [x + reach, y + reach, z + up])
    }
}

impl ChangeableModel for UavModel {
    type Change = UavChange;
    type SpatialKey = UavKey;

    fn spatial_key(&self, s: &UavState) -> UavKey {
        let (p, t) = (s.position, s.target);
        [p[0], p[1], p[2], t[0], t[1], t[2]]
    }

    /// Cells one action's reach across in position, the target's part undivided: a change's
    /// regions are its boxes grown by that reach.
    fn index_cell(&self) -> Option<UavKey> {
        let (horizontal, vertical) = self.reach();
        Some([horizontal, horizontal, vertical, f64::INFINITY, f64::INFINITY, f64::INFINITY])
    }

    fn apply_change(&mut self, change: &UavChange) -> Result<ChangeImpact<UavKey>, ModelError> {
        self.change(change).map_err(|e| ModelError::Callback { callback: "apply_change", message: e.to_string() })
    }

    fn refine(&self, region: &AffectedRegion<UavKey>, s: &UavState) -> ChangeFlags {
        let Some(c) = &self.change else { return region.flags };
        let p = s.position;
        let mut flags = ChangeFlags::NONE;
        if region.flags.contains(ChangeFlags::DELETED) {
            let r2 = self.collision_radius * self.collision_radius;
            if c.added.iter().any(|b| b.distance_squared(p) < r2 || b.contains(s.target)) {
                flags |= ChangeFlags::DELETED;
            }
        }
        if region.flags.contains(ChangeFlags::TRANSITION) {
            let reach = self.swept(s).inflated(self.collision_radius);
            if c.added.iter().chain(&c.removed).any(|b| b.intersects(&reach)) {
                flags |= ChangeFlags::TRANSITION;
            }
        }
        if region.flags.contains(ChangeFlags::OBSERVATION) {
            let range2 = self.scenario.observation.front_camera.range.powi(2);
            let within = |t: &Vec3| (0..3).map(|i| (t[i] - p[i]).powi(2)).sum::<f64>() <= range2;
            let occluded = |t: &Vec3| c.added.iter().chain(&c.removed).any(|b| b.segment_crosses_interior(p, *t));
            if c.changed_tags.iter().any(within) || c.all_tags.iter().any(|t| within(t) && occluded(t)) {
                flags |= ChangeFlags::OBSERVATION;
            }
        }
        flags
    }

    /// Replays the stored flight with the heading deviation recovered from its end heading (a
    /// flight that ended early, in a collision or out of the region, is not replayed: `None`);
    /// unchanged when the changed model flies it to the same state with the same reward and the
    /// same tag and target readings (the odometry noise then gives the same cell).
    ///
    /// Under the drift model the deviation includes the heading bias, and the velocity bias and
    /// the unforeseen motion move the vehicle after its flight, by an amount no obstacle
    /// changes: the horizontal end is not compared (were it, no drift step would replay), and
    /// the tag is the one read where the action started.
    fn step_unchanged(&self, s: &UavState, action: ActionId, next: &UavState, o: &UavObservation, reward: f64, _flags: ChangeFlags) -> Option<bool> {
        if action >= self.num_actions() {
            return None;
        }
        let c = self.command(action);
        let settled = *self.scenario.step_response.heading.last()?;
        let turn = wrap_angle(c.heading - s.heading);
        let deviation = next.heading - s.heading - turn * settled;
        if (deviation + f64::from(s.odometry.heading_bias)).abs() > self.scenario.motion.heading_deviation_limit_deg.to_radians() + 1e-9 {
            return None;
        }
        let (replayed, event) = self.fly(s, action, deviation);
        if event != Event::None {
            return Some(false);
        }
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
        let compared = if self.odometry_drifts() { 2..3 } else { 0..3 };
        let same = compared.into_iter().all(|i| close(replayed.position[i], next.position[i]))
            && close(replayed.heading, next.heading)
            && close(replayed.forward_velocity, next.forward_velocity)
            && close(replayed.lateral_velocity, next.lateral_velocity);
        if !same {
            return Some(false);
        }
        let (r, terminal) = self.outcome(&replayed, event);
        let tag = if self.odometry_drifts() { self.visible_tag(s) } else { self.visible_tag(&replayed) };
        Some(!terminal && r == reward && tag == o.tag && self.target_image_cell(&replayed) == o.target)
    }

    /// A new target prior: the target redrawn from it (inside the region, outside obstacles);
    /// the UAV's part of the state is kept.
    fn remap_state(&self, s: &UavState, rng: &mut Rng) -> Result<Option<UavState>, ModelError> {
        let (mean, sd) = (self.target_mean, self.target_sd);
        let draw = |rng: &mut Rng| std::array::from_fn(|i| mean[i] + sd[i] * rng::standard_normal(rng));
        let inside_obstacle = |p: Vec3| self.airspace.obstacles().iter().any(|o| o.contains(p));
        let target = self.sample_free("the target", rng, draw, |p| self.in_region(p) && !inside_obstacle(p))?;
        Ok(Some(UavState { target, ..*s }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Face, Tag, builtin};
    use super::super::state::Odometry;
    use crate::solvers::{Abt, AbtConfig, Budget, ChangeHandling};

    const FORWARD: ActionId = 0;
    const BACKWARD: ActionId = 1;

    fn four() -> UavModel {
        let name = "paper-four-obstacles-tags";
        UavModel::new(&Scenario::from_toml(builtin(name).unwrap(), name).unwrap(), 0).unwrap()
    }

    fn at(p: Vec3) -> UavState {
        UavState::at_rest(p, 90f64.to_radians(), [2.65, -2.33, 0.15])
    }

    fn flags(m: &UavModel, impact: &ChangeImpact<UavKey>, s: &UavState) -> ChangeFlags {
        crate::changes::flags_of(m, impact, s)
    }

    /// A box across the gap between T2 and T3, on the way from the start to the target.
    fn gap_block() -> UavChange {
        UavChange::AddObstacle { name: "block".into(), min: [2.0, -1.5, 0.0], max: [3.4, -0.9, 2.2], tags: vec![] }
    }

    #[test]
    fn a_new_obstacle_deletes_touching_states_and_changes_nearby_transitions() {
        let mut m = four();
        let impact = m.change(&gap_block()).unwrap();
        assert!(m.collides([2.7, -1.2, 0.8]));
        // Inside, or within the collision radius: impossible now.
        assert!(flags(&m, &impact, &at([2.7, -1.2, 0.8])).contains(ChangeFlags::DELETED));
        assert!(flags(&m, &impact, &at([2.7, -0.7, 0.8])).contains(ChangeFlags::DELETED));
        // 0.5 m in front: not touching, but an action can fly into it.
        let near = flags(&m, &impact, &at([2.7, -0.4, 0.8]));
        assert!(near.contains(ChangeFlags::TRANSITION) && !near.contains(ChangeFlags::DELETED), "{near:?}");
        // Far away: untouched.
        assert!(flags(&m, &impact, &at([2.7, 3.5, 0.8])).is_empty());
        // A moving state reaches further than one at rest.
        let mut fast = at([2.7, 0.0, 0.8]);
        assert!(flags(&m, &impact, &fast).is_empty());
        fast.forward_velocity = -0.6;
        fast.lateral_velocity = 0.6;
        assert!(flags(&m, &impact, &fast).contains(ChangeFlags::TRANSITION));
        // A state whose target is inside the new obstacle is impossible.
        let mut s = at([2.7, 3.5, 0.8]);
        s.target = [2.5, -1.2, 0.15];
        assert!(flags(&m, &impact, &s).contains(ChangeFlags::DELETED));
    }

    #[test]
    fn an_obstacle_between_the_uav_and_a_tag_changes_the_observation() {
        let mut m = four();
        let s = at([3.0, 1.0, 0.8]);
        assert_eq!(m.visible_tag(&s), Some(1));
        let screen = UavChange::AddObstacle { name: "screen".into(), min: [2.8, 1.3, 0.0], max: [3.2, 1.5, 2.2], tags: vec![] };
        let impact = m.change(&screen).unwrap();
        assert_eq!(m.visible_tag(&s), None);
        assert!(flags(&m, &impact, &s).contains(ChangeFlags::OBSERVATION));
        // Beside the screen with a clear view of the tag: only the transition may change.
        let side = at([3.8, 1.2, 0.8]);
        assert!(!flags(&m, &impact, &side).contains(ChangeFlags::OBSERVATION));
    }

    #[test]
    fn moved_and_removed_obstacles_change_transitions_at_both_places() {
        let mut m = four();
        let impact = m.change(&UavChange::MoveObstacle { name: "T1-ahead".into(), min: [4.4, 1.9, 0.0], max: [5.6, 2.5, 2.2] }).unwrap();
        // Next to where T1 was and next to where it is now; its tag moved along.
        assert!(flags(&m, &impact, &at([3.0, 1.4, 0.8])).contains(ChangeFlags::TRANSITION));
        assert!(flags(&m, &impact, &at([5.0, 1.4, 0.8])).contains(ChangeFlags::TRANSITION));
        assert!(flags(&m, &impact, &at([5.0, 1.4, 0.8])).contains(ChangeFlags::OBSERVATION));
        assert_eq!(m.visible_tag(&at([5.0, 1.2, 0.8])), Some(1));
        assert_eq!(m.visible_tag(&at([3.0, 1.2, 0.8])), None);
        assert!(!m.collides([3.0, 2.2, 0.8]) && m.collides([5.0, 2.2, 0.8]));
        let impact = m.change(&UavChange::RemoveObstacle { name: "T4-far".into() }).unwrap();
        assert!(flags(&m, &impact, &at([1.4, 3.4, 0.8])).contains(ChangeFlags::TRANSITION | ChangeFlags::OBSERVATION));
        assert!(flags(&m, &impact, &at([4.0, -2.0, 0.8])).is_empty());
        assert!(m.change(&UavChange::RemoveObstacle { name: "T4-far".into() }).unwrap_err().problem.contains("no obstacle"));
    }

    #[test]
    fn new_tags_change_observations_within_camera_range() {
        let mut m = four();
        let tag = Tag { id: 9, face: Face::NegY, center: Some([4.0, -1.5, 0.8]), size: None, dictionary: None };
        let impact = m.change(&UavChange::SetTags { obstacle: "T3-gap-right".into(), tags: vec![tag] }).unwrap();
        assert!(flags(&m, &impact, &at([4.0, -2.2, 0.8])).contains(ChangeFlags::OBSERVATION));
        assert!(!flags(&m, &impact, &at([4.0, -2.2, 0.8])).contains(ChangeFlags::TRANSITION));
        assert!(flags(&m, &impact, &at([4.0, -3.0, 0.8])).is_empty());
        // The old tag 3 disappeared: near it, observations change too.
        assert!(flags(&m, &impact, &at([3.9, -2.0, 0.8])).contains(ChangeFlags::OBSERVATION));
        let dup = Tag { id: 1, face: Face::NegY, center: None, size: None, dictionary: None };
        assert!(m.change(&UavChange::SetTags { obstacle: "T3-gap-right".into(), tags: vec![dup] }).unwrap_err().problem.contains("used twice"));
    }

    #[test]
    fn a_change_keeps_the_planning_models_safety_margin() {
        let text = format!("{}\n[planner]\nsafety_margin = 0.1\n", crate::scenario::builtin("paper-four-obstacles-tags").unwrap());
        let s = Scenario::from_toml(&text, "margin").unwrap();
        let mut m = UavModel::for_planning(&s, s.target.locations[0]).unwrap();
        let radius = m.collision_radius;
        assert!((radius - s.uav.collision_radius - 0.1).abs() < 1e-12);
        m.change(&gap_block()).unwrap();
        assert_eq!(m.collision_radius, radius);
    }

    #[test]
    fn a_new_target_prior_remaps_the_target_only() {
        let mut m = four();
        let impact = m.change(&UavChange::TargetPrior { mean: [5.0, 5.0, 0.15], sd: Some([0.1, 0.1, 0.0]) }).unwrap();
        assert!(impact.remap && impact.regions.is_empty());
        let mut rng = rng::seeded(1);
        let s = at([3.0, 0.5, 0.8]);
        let r = m.remap_state(&s, &mut rng).unwrap().unwrap();
        assert_eq!(r.position, s.position);
        assert!((r.target[0] - 5.0).abs() < 0.6 && (r.target[1] - 5.0).abs() < 0.6 && r.target[2] == 0.15, "{r:?}");
        assert_eq!(m.target_mean(), [5.0, 5.0, 0.15]);
    }

    #[test]
    fn regions_hold_every_state_the_exact_tests_flag() {
        // Random states: whenever the exact test would flag a state, its key lies in a region
        // with that flag (the index may miss nothing).
        let mut m = four();
        let impact = m.change(&gap_block()).unwrap();
        let mut rng = rng::seeded(4);
        let mut hits = 0;
        for _ in 0..20_000 {
            let u = |rng: &mut Rng, lo: f64, hi: f64| lo + (hi - lo) * rng::uniform(rng);
            let mut s = at([u(&mut rng, 0.0, 6.0), u(&mut rng, -3.0, 2.0), u(&mut rng, 0.2, 2.0)]);
            s.forward_velocity = u(&mut rng, -0.6, 0.6);
            s.lateral_velocity = u(&mut rng, -0.6, 0.6);
            let all = AffectedRegion { min: [-FAR; 6], max: [FAR; 6], flags: ChangeFlags::DELETED | ChangeFlags::TRANSITION | ChangeFlags::OBSERVATION };
            let exact = m.refine(&all, &s);
            let found = flags(&m, &impact, &s);
            assert_eq!(found, exact, "{s:?}");
            hits += usize::from(!exact.is_empty());
        }
        assert!(hits > 1000, "{hits}");
    }

    #[test]
    fn stored_steps_replay_unchanged_unless_they_meet_the_change() {
        // Both odometry models; under the drift model with a 2° heading bias sd and a 0.02 m/s
        // velocity bias drawn into the states flown.
        let mut sc = Scenario::from_toml(builtin("paper-four-obstacles-tags").unwrap(), "four").unwrap();
        sc.sensors.velocity_bias_sd = 0.02;
        sc.sensors.heading_bias_sd_deg = 2.0;
        for odometry_model in [crate::scenario::OdometryModel::Independent, crate::scenario::OdometryModel::Drift] {
            sc.planner.odometry_model = odometry_model;
            replays_unchanged_unless_they_meet_the_change(&sc);
        }
    }

    fn replays_unchanged_unless_they_meet_the_change(sc: &Scenario) {
        let old = UavModel::new(sc, 0).unwrap();
        let mut m = old.clone();
        m.change(&gap_block()).unwrap();
        let mut rng = rng::seeded(9);
        let odometry = old.sample_initial_state(&mut rng).unwrap().odometry;
        let at = |p: Vec3| UavState { odometry: Odometry { fixed_at: [p[0], p[1]], ..odometry }, ..at(p) };
        let (mut unchanged, mut changed) = (0, 0);
        for i in 0..400 {
            // Flying backward towards the gap from various distances, at rest or moving.
            let mut s = at([2.7, -0.9 + 0.01 * (i % 200) as f64, 0.8]);
            if i >= 200 {
                s.forward_velocity = -0.6;
            }
            let step = old.step(&s, BACKWARD, &mut rng).unwrap();
            if step.terminal {
                continue;
            }
            match m.step_unchanged(&s, BACKWARD, &step.state, &step.observation, step.reward, ChangeFlags::TRANSITION) {
                Some(true) => {
                    unchanged += 1;
                    // The flight clears the block (y ≥ −0.9) by the collision radius; under the
                    // drift model the bias (0.02 m/s for 1 s) and 4 sds of the 0.04 m unforeseen
                    // motion may move its end closer afterwards.
                    let slack = if old.odometry_drifts() { 0.2 } else { 0.0 };
                    assert!(step.state.position[1] >= -0.9 + 0.3 - slack, "{:?}", step.state.position);
                }
                Some(false) => changed += 1,
                None => panic!("a plain flight replays"),
            }
        }
        assert!(unchanged > 50 && changed > 50, "{unchanged} {changed}");
        // Far from the change every flight replays unchanged.
        for _ in 0..100 {
            let s = at([4.5, 3.0, 0.8]);
            let step = old.step(&s, FORWARD, &mut rng).unwrap();
            assert_eq!(m.step_unchanged(&s, FORWARD, &step.state, &step.observation, step.reward, ChangeFlags::TRANSITION), Some(true));
        }
    }

    #[test]
    fn abt_revises_its_tree_for_a_new_obstacle() {
        let m = four();
        let config = AbtConfig { budget: Budget::simulations(3000), seed: 3, ..AbtConfig::default() };
        let mut abt = Abt::new(m.clone(), config).unwrap();
        abt.plan().unwrap();
        let before = abt.tree_stats();
        let report = abt.apply_change(&gap_block()).unwrap();
        assert!(report.flagged_entries > 0 && report.revised_sequences > 0, "{report:?}");
        assert!(abt.model().collides([2.7, -1.2, 0.8]));
        let after = abt.tree_stats();
        assert_eq!(after.root_visits, before.root_visits - report.deleted_sequences as u64);
        assert!(after.entries > before.entries);
        // Nothing stored below the root sits inside the new obstacle any more... checked by
        // planning on and by the reset variant, which starts again.
        abt.plan().unwrap();
        let mut reset = Abt::new(m, AbtConfig { changes: ChangeHandling::Reset, ..config }).unwrap();
        reset.plan().unwrap();
        assert!(reset.apply_change(&gap_block()).unwrap().reset);
        assert_eq!(reset.root_visits(), 0);
        assert_eq!(reset.model().num_actions(), 7);
    }
}
