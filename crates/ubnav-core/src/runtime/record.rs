//! What a mission leaves behind (`mission.json`): outcome, trajectories, actions, observations,
//! rewards, belief snapshots and planner statistics. Wall-clock measurements live only under
//! keys named `timing`, so two lock-step missions with the same seed and a simulation budget
//! give identical records apart from them.

use std::time::Duration;

use schemars::JsonSchema;
use serde::Serialize;

use super::Clock;
use super::consistency::{self, BeliefCheck};
use crate::belief::ParticleBelief;
use crate::geometry::Vec3;
use crate::models::uav::{UavModel, UavObservation, UavState};
use crate::observation::Estimate;
use crate::pomdp::{ActionId, Pomdp};
use crate::rng::{self, Rng};
use crate::scenario::Scenario;
use crate::solvers::{Plan, PlanStats, UpdateReport};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Detected,
    Collision,
    OutOfRegion,
    Timeout,
    /// The link to the vehicle stayed silent beyond `failsafe.link_land_after`; it landed.
    LinkLost,
    /// The estimated position left the flying region by more than the geofence margin.
    Geofence,
    /// The operator aborted the mission.
    Aborted,
    /// A pilot took the vehicle out of the external-control mode (or disarmed it): the mission
    /// stopped commanding it.
    Preempted,
    /// The vehicle did not take off (arming refused, the take-off not reached or not steady in
    /// time); it was told to land.
    TakeoffFailed,
    /// The mission stopped on an error (the `failed` event says which: a driver or camera that
    /// failed, a real-time pacing out of range); the vehicle was told to land.
    Failed,
}

impl Outcome {
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Detected => "detected",
            Outcome::Collision => "collision",
            Outcome::OutOfRegion => "out_of_region",
            Outcome::Timeout => "timeout",
            Outcome::LinkLost => "link_lost",
            Outcome::Geofence => "geofence",
            Outcome::Aborted => "aborted",
            Outcome::Preempted => "preempted",
            Outcome::TakeoffFailed => "takeoff_failed",
            Outcome::Failed => "failed",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct ObservationRecord {
    pub cell: [i32; 3],
    pub tag: Option<u32>,
    pub target: Option<[u16; 2]>,
}

impl From<&UavObservation> for ObservationRecord {
    fn from(o: &UavObservation) -> Self {
        Self { cell: o.cell, tag: o.tag, target: o.target }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct BeliefRecord {
    /// How many particles the belief had.
    pub particles: usize,
    /// A uniform subsample of the UAV and target positions.
    pub uav: Vec<Vec3>,
    pub target: Vec<Vec3>,
}

#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct StepRecord {
    pub index: usize,
    /// Flight time when the action started (s).
    pub time: f64,
    /// The action flown; `None` when the vehicle held position instead (planner fallback).
    pub action: Option<ActionId>,
    pub action_name: String,
    /// The pose the observation module predicted for the action's end, and the observation
    /// of it the belief was advanced with.
    pub predicted_pose: Option<[f64; 4]>,
    pub observation: Option<ObservationRecord>,
    pub reward: f64,
    /// Poses at the action's end.
    pub true_pose: Option<[f64; 4]>,
    pub estimated_pose: [f64; 4],
    /// The statistics of the plan that chose the action (its time is under `timing`).
    pub planner: Option<PlanStats>,
    /// The belief when the action started.
    pub belief: BeliefRecord,
    /// That belief against the true position (simulation only).
    pub consistency: Option<BeliefCheck>,
    /// How the belief followed the previous action's observation.
    pub update: Option<UpdateReport>,
    /// AR-tag fixes the observation module applied while the action flew (each resets the
    /// estimate; the planner's belief takes a fix only when one is read as an action starts).
    pub tag_fixes: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct EventRecord {
    pub time: f64,
    pub kind: String,
    pub detail: String,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, JsonSchema)]
pub struct Trajectory {
    pub time: Vec<f64>,
    pub true_pose: Vec<[f64; 4]>,
    pub estimated_pose: Vec<[f64; 4]>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, JsonSchema)]
pub struct Timing {
    /// Wall-clock time of the take-off (ns since the Unix epoch): real-time logs are stamped
    /// from it.
    pub takeoff_unix_ns: u64,
    pub wall_seconds: f64,
    /// Planning time of each step's plan (s).
    pub planning_seconds: Vec<f64>,
    /// Real time, per plan: how long before its deadline (the end of the action it was made
    /// during) the answer came (s; negative when late), and the margin its search stopped short
    /// of the deadline by (s).
    pub planner_slack_seconds: Vec<f64>,
    pub planning_margin_seconds: Vec<f64>,
}

fn no_drift(drift: &[f64; 2]) -> bool {
    *drift == [0.0; 2]
}

#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct MissionRecord {
    pub scenario: String,
    /// The whole scenario as flown (TOML with every default filled in): reports draw from it.
    /// Not required of a record: those written before it was kept are still read.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub scenario_toml: String,
    pub solver: String,
    pub seed: u64,
    pub clock: &'static str,
    pub start: Vec3,
    /// How far the take-off moved the vehicle from `start` (x, y, m), by the vehicle's own
    /// local position: the dead reckoning starts there. Left out where it is 0 (simulation),
    /// so records written before it was kept are still read.
    #[serde(skip_serializing_if = "no_drift")]
    pub takeoff_drift: [f64; 2],
    /// The true target position, when known (simulation).
    pub target: Option<Vec3>,
    pub target_belief_mean: Vec3,
    pub action_names: Vec<String>,
    pub outcome: Outcome,
    /// Time from the end of the hover to the end of the mission (s).
    pub flight_time: f64,
    /// Mission time (s since take-off) at the end of the hover: step and event times count
    /// from it, trajectory times from the take-off.
    pub flight_start: f64,
    pub discounted_return: f64,
    pub steps: usize,
    pub tag_fixes: usize,
    /// The fraction of steps whose true horizontal position lay inside the belief's 95% region,
    /// and the mean NEES over the steps (`StepRecord::consistency`; simulation only).
    pub belief_coverage_95: Option<f64>,
    pub belief_nees_mean: Option<f64>,
    /// Where the observation module put the target when the camera saw it.
    pub detected_target_position: Option<Vec3>,
    pub records: Vec<StepRecord>,
    pub trajectory: Trajectory,
    pub events: Vec<EventRecord>,
    pub timing: Timing,
    #[serde(skip)]
    discount: f64,
    #[serde(skip)]
    record_particles: usize,
    #[serde(skip)]
    pending_update: Option<(usize, UpdateReport)>,
}

/// What is known of a step when its action starts.
pub(crate) struct StepStart {
    pub index: usize,
    pub time: f64,
    pub action: Option<ActionId>,
    pub predicted: Option<Estimate>,
    pub observation: Option<UavObservation>,
    pub plan: Option<Plan>,
    pub belief: BeliefRecord,
    pub consistency: Option<BeliefCheck>,
}

pub(super) fn pose(e: &Estimate) -> [f64; 4] {
    [e.position[0], e.position[1], e.position[2], e.heading]
}

impl MissionRecord {
    pub(crate) fn new(scenario: &Scenario, model: &UavModel, solver: &str, seed: u64, clock: Clock) -> Self {
        Self {
            scenario: scenario.scenario.name.clone(),
            scenario_toml: scenario.to_toml(),
            solver: solver.to_owned(),
            seed,
            clock: match clock {
                Clock::Lockstep => "lockstep",
                Clock::Realtime => "realtime",
            },
            start: scenario.uav.start,
            takeoff_drift: [0.0; 2],
            target: None,
            target_belief_mean: model.target_mean(),
            action_names: (0..model.num_actions()).map(|a| model.action_name(a)).collect(),
            outcome: Outcome::Timeout,
            flight_time: 0.0,
            flight_start: 0.0,
            discounted_return: 0.0,
            steps: 0,
            tag_fixes: 0,
            belief_coverage_95: None,
            belief_nees_mean: None,
            detected_target_position: None,
            records: Vec::new(),
            trajectory: Trajectory::default(),
            events: Vec::new(),
            timing: Timing::default(),
            discount: model.discount(),
            record_particles: scenario.runtime.record_particles,
            pending_update: None,
        }
    }

    pub(crate) fn event(&mut self, time: f64, kind: &str, detail: &str) {
        self.events.push(EventRecord { time, kind: kind.to_owned(), detail: detail.to_owned() });
    }

    pub(crate) fn note_update(&mut self, step: usize, u: &UpdateReport) {
        self.pending_update = Some((step, *u));
    }

    pub(crate) fn belief_snapshot(&self, belief: &ParticleBelief<UavState>, rng: &mut Rng) -> BeliefRecord {
        let p = belief.particles();
        let keep = self.record_particles.min(p.len());
        let chosen: Vec<&UavState> = if keep == p.len() { p.iter().collect() } else { (0..keep).map(|_| &p[rng::index(rng, p.len())]).collect() };
        BeliefRecord { particles: p.len(), uav: chosen.iter().map(|s| s.position).collect(), target: chosen.iter().map(|s| s.target).collect() }
    }

    pub(crate) fn push_step(&mut self, start: StepStart, reward: f64, true_pose: Option<[f64; 4]>, estimated_pose: [f64; 4], tag_fixes: usize) {
        self.discounted_return += self.discount.powi(start.index as i32) * reward;
        let planner = start.plan.as_ref().map(|p| {
            self.timing.planning_seconds.push(p.stats.elapsed.as_secs_f64());
            // The time is kept under `timing` alone, so that records of equal flights are equal.
            PlanStats { elapsed: Duration::ZERO, ..p.stats.clone() }
        });
        let update = match self.pending_update.take() {
            Some((step, u)) if step == start.index => Some(u),
            _ => None,
        };
        self.records.push(StepRecord {
            index: start.index,
            time: start.time,
            action_name: self.action_name(start.action),
            action: start.action,
            predicted_pose: start.predicted.as_ref().map(pose),
            observation: start.observation.as_ref().map(ObservationRecord::from),
            reward,
            true_pose,
            estimated_pose,
            planner,
            belief: start.belief,
            consistency: start.consistency,
            update,
            tag_fixes,
        });
        self.steps = self.records.len();
    }

    /// The name of a step's action; `None` is holding position (planner fallback or change).
    pub(crate) fn action_name(&self, action: Option<ActionId>) -> String {
        action.map_or_else(|| "hold (planner fallback)".to_owned(), |a| self.action_names[a].clone())
    }

    pub(crate) fn push_trajectory(&mut self, time: f64, true_pose: Option<[f64; 4]>, estimated_pose: [f64; 4]) {
        let t = &mut self.trajectory;
        t.time.push(time);
        if let Some(p) = true_pose {
            t.true_pose.push(p);
        }
        t.estimated_pose.push(estimated_pose);
    }

    pub(crate) fn finish(&mut self, outcome: Outcome, flight_time: f64, tag_fixes: usize, wall: Duration) {
        self.outcome = outcome;
        self.flight_time = flight_time;
        self.tag_fixes = tag_fixes;
        let summary = consistency::summarise(self.records.iter().filter_map(|s| s.consistency.as_ref()));
        (self.belief_coverage_95, self.belief_nees_mean) = (summary.map(|s| s.0), summary.map(|s| s.1));
        self.timing.wall_seconds = wall.as_secs_f64();
    }

    /// Success in the paper's sense: the target detected, no collision.
    pub fn success(&self) -> bool {
        self.outcome == Outcome::Detected
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("mission records serialise")
    }
}

/// The JSON Schema (draft 2020-12) of a mission record as [`MissionRecord::to_json`] writes it:
/// the one description of `mission.json`, which the Python package validates records against.
pub fn mission_record_schema() -> serde_json::Value {
    schemars::generate::SchemaSettings::draft2020_12().for_serialize().into_generator().into_root_schema_for::<MissionRecord>().to_value()
}
