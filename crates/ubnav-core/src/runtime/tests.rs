//! The runtime end to end: a complete short mission, determinism, the hover fallback and the
//! deadline guarantee.

use std::sync::Arc;
use std::time::Duration;

use super::*;
use crate::scenario::builtin;
use crate::solvers::{AbtConfig, Budget, FromSettings, Pomcp, PomcpConfig, SolverKind};
use crate::vehicle::sim::SimVehicle;
use crate::vehicle::VehicleDriver;

fn scenario(name: &str) -> Scenario {
    Scenario::from_toml(builtin(name).unwrap(), name).unwrap()
}

fn lockstep(seed: u64, simulations: u64) -> SimulationOptions {
    SimulationOptions { solver: SolverKind::Pomcp, budget: Some(Budget::simulations(simulations)), threads: 1, seed, clock: Clock::Lockstep }
}

#[test]
fn the_record_schema_requires_every_key_a_record_has() {
    // Required keys of the schema against the keys a flown record serialises, at the top and
    // in a step: the schema describes the record, not a hand-kept copy of it.
    let sc = scenario("paper-five-obstacles");
    let record: serde_json::Value = serde_json::from_str(&simulate(&sc, [5.0, 1.0, 0.15], &lockstep(3, 200)).unwrap().to_json()).unwrap();
    let schema = mission_record_schema();
    let required = |s: &serde_json::Value| -> Vec<String> { s["required"].as_array().unwrap().iter().map(|k| k.as_str().unwrap().to_owned()).collect() };
    let keys = |v: &serde_json::Value| -> Vec<String> { v.as_object().unwrap().keys().cloned().collect() };
    let sorted = |mut v: Vec<String>| { v.sort(); v };
    // The scenario as flown is the one key a record may lack (records written before it was kept).
    let mut required_top = required(&schema);
    required_top.push("scenario_toml".into());
    assert!(schema["properties"]["scenario_toml"].is_object());
    assert_eq!(sorted(required_top), sorted(keys(&record)));
    assert_eq!(sorted(required(&schema["$defs"]["StepRecord"])), sorted(keys(&record["records"][0])));
    // The solvers' statistics are described field by field, not as any object.
    let step = &record["records"][1];
    assert_eq!(sorted(required(&schema["$defs"]["PlanStats"])), sorted(keys(&step["planner"])));
    assert_eq!(sorted(required(&schema["$defs"]["ActionStats"])), sorted(keys(&step["planner"]["root_actions"][0])));
    assert_eq!(sorted(required(&schema["$defs"]["UpdateReport"])), sorted(keys(&step["update"])));
    assert_eq!(schema["properties"]["outcome"]["$ref"], "#/$defs/Outcome");
    let outcomes: Vec<serde_json::Value> = schema["$defs"]["Outcome"]["oneOf"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|s| s["enum"].as_array().cloned().unwrap_or_else(|| vec![s["const"].clone()]))
        .collect();
    let all = [Outcome::Detected, Outcome::Collision, Outcome::OutOfRegion, Outcome::Timeout, Outcome::LinkLost, Outcome::Geofence, Outcome::Aborted, Outcome::Preempted, Outcome::TakeoffFailed, Outcome::Failed];
    assert_eq!(outcomes, all.map(|o| serde_json::Value::from(o.name())));
}

#[test]
fn a_short_mission_finds_the_target_beside_the_start() {
    let sc = scenario("paper-five-obstacles");
    let r = simulate(&sc, [5.0, 1.0, 0.15], &lockstep(3, 1500)).unwrap();
    assert_eq!(r.outcome, Outcome::Detected, "{:?}", r.events);
    assert!(r.flight_time > 1.0 && r.flight_time < 15.0, "{}", r.flight_time);
    assert_eq!(r.steps, r.records.len());
    // Table 2: −2 per move, +300 on the action that detects, discounted by 0.97 per step.
    let expected: f64 = r.records.iter().map(|s| 0.97f64.powi(s.index as i32) * s.reward).sum();
    assert!((r.discounted_return - expected).abs() < 1e-9);
    assert_eq!(r.records.last().unwrap().reward, 300.0);
    assert!(r.records[..r.steps - 1].iter().all(|s| s.reward == -2.0));
    // 10 Hz trajectories over the hover and the flight, true and estimated.
    let expected_samples = ((sc.vehicle.hover_time + r.flight_time) * 10.0).floor() as usize;
    assert!(r.trajectory.time.len().abs_diff(expected_samples) <= 1);
    assert_eq!(r.trajectory.true_pose.len(), r.trajectory.estimated_pose.len());
    // The camera saw the target: the observation module put it close to the truth.
    let seen = r.detected_target_position.unwrap();
    assert!((seen[0] - 5.0).hypot(seen[1] - 1.0) < 0.6, "{seen:?}");
    assert!(r.records.iter().all(|s| s.belief.particles >= 1 && s.belief.uav.len() <= sc.runtime.record_particles));
}

fn without_timing(r: &MissionRecord) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
    v.as_object_mut().unwrap().remove("timing");
    v
}

#[test]
fn same_seed_same_mission_in_lockstep() {
    let sc = scenario("paper-four-obstacles-tags");
    let target = sc.target.locations[0];
    let a = simulate(&sc, target, &lockstep(7, 400)).unwrap();
    let b = simulate(&sc, target, &lockstep(7, 400)).unwrap();
    assert!(a.steps > 1);
    assert_eq!(without_timing(&a), without_timing(&b));
    let c = simulate(&sc, target, &lockstep(8, 400)).unwrap();
    assert_ne!(without_timing(&a), without_timing(&c));
}

/// The tag-seeking scenario's planner detours to read the tag beside the gap (under a strong
/// velocity bias): each action's record counts the fixes applied while it flew (the tag is out
/// of view from the take-off's hover, so they are all of the mission's).
#[test]
fn each_step_counts_the_tag_fixes_applied_while_it_flew() {
    let text = format!("{}\n[sensors]\nvelocity_bias_sd = 0.03\n", include_str!("../../../../scenarios/tag-seeking-narrow-gap.toml"));
    let sc = Scenario::from_toml(&text, "tag-seeking").unwrap();
    let r = simulate(&sc, sc.target.locations[0], &lockstep(1, 3000)).unwrap();
    let during: usize = r.records.iter().map(|s| s.tag_fixes).sum();
    assert!(during > 0 && during == r.tag_fixes, "{during} of {}", r.tag_fixes);
}

/// A solver whose plans fail or take long on chosen calls.
struct Faulty<S> {
    inner: S,
    calls: usize,
    fail_on: Vec<usize>,
    sleep: Duration,
    /// Calls that take this much longer still.
    slow_on: (Vec<usize>, Duration),
    /// How long meeting a change of the environment takes.
    change_sleep: Duration,
}

impl<S> Faulty<S> {
    /// `inner`, prompt and never failing.
    fn new(inner: S) -> Self {
        Self { inner, calls: 0, fail_on: vec![], sleep: Duration::ZERO, slow_on: (vec![], Duration::ZERO), change_sleep: Duration::ZERO }
    }
}

impl<S: OnlineSolver> OnlineSolver for Faulty<S> {
    type Model = S::Model;
    fn model(&self) -> &S::Model {
        self.inner.model()
    }
    fn plan(&mut self) -> Result<Plan, SolverError> {
        self.calls += 1;
        std::thread::sleep(self.sleep);
        if self.slow_on.0.contains(&self.calls) {
            std::thread::sleep(self.slow_on.1);
        }
        if self.fail_on.contains(&self.calls) {
            return Err(SolverError::NoLegalAction);
        }
        self.inner.plan()
    }
    fn update(&mut self, action: ActionId, observation: &<S::Model as Pomdp>::Observation) -> Result<UpdateReport, SolverError> {
        self.inner.update(action, observation)
    }
    fn reset(&mut self, belief: ParticleBelief<<S::Model as Pomdp>::State>) -> Result<(), SolverError> {
        self.inner.reset(belief)
    }
    fn refine_belief(&mut self, belief: ParticleBelief<<S::Model as Pomdp>::State>) -> Result<(), SolverError> {
        self.inner.refine_belief(belief)
    }
    fn belief(&self) -> &ParticleBelief<<S::Model as Pomdp>::State> {
        self.inner.belief()
    }
    fn set_budget(&mut self, budget: Budget) -> Result<(), SolverError> {
        self.inner.set_budget(budget)
    }
}

impl<S: AdaptiveSolver<Change>> AdaptiveSolver<Change> for Faulty<S> {
    fn apply_change(&mut self, change: &Change) -> Result<(), SolverError> {
        std::thread::sleep(self.change_sleep);
        self.inner.apply_change(change)
    }
}

fn faulty_mission(sc: &Scenario, clock: Clock, fail_on: Vec<usize>, sleep: Duration, budget: Budget) -> MissionRecord {
    faulty_mission_with(sc, clock, budget, |f| Faulty { fail_on, sleep, ..f })
}

/// A mission of `sc` on the simulator whose POMCP solver `faulty` makes fail or take long.
fn faulty_mission_with(sc: &Scenario, clock: Clock, budget: Budget, faulty: impl FnOnce(Faulty<Pomcp<Arc<UavModel>>>) -> Faulty<Pomcp<Arc<UavModel>>>) -> MissionRecord {
    let target = [5.0, 6.0, 0.15];
    let model = Arc::new(UavModel::with_target(sc, target).unwrap());
    let mut vehicle = SimVehicle::new(sc, model.clone(), sc.uav.start, sc.uav.heading_deg.to_radians(), target, 1);
    let inner = Pomcp::new(model.clone(), PomcpConfig::from_settings(&planner_settings(sc, budget, 1, 2))).unwrap();
    let mut solver = faulty(Faulty::new(inner));
    Mission::new(sc, model, &mut vehicle, clock, 1, "pomcp", Some(target)).with_budget(budget).fly(&mut solver)
}

#[test]
fn in_real_time_the_solver_meets_a_change_while_the_vehicle_is_driven() {
    let mut sc = scenario("paper-five-obstacles");
    sc.vehicle.hover_time = 0.5;
    sc.runtime.time_limit = 3.0;
    sc.changes.push(ScheduledChange { time: 1.0, change: Change::RemoveObstacle { name: "E-low".into() } });
    // Meeting the change takes 0.6 s of a 1 s held action: the ticks go on meanwhile, so the
    // mission's wall time follows its flight time instead of falling 0.6 s behind.
    let r = faulty_mission_with(&sc, Clock::Realtime, Budget::time(Duration::from_millis(100)), |f| Faulty { change_sleep: Duration::from_millis(600), ..f });
    assert_eq!(r.events.iter().filter(|e| e.kind == "environment_change").count(), 1, "{:?}", r.events);
    assert!(r.events.iter().all(|e| e.kind != "planner_late"), "{:?}", r.events);
    let behind = r.timing.wall_seconds - (sc.vehicle.hover_time + r.flight_time);
    assert!(behind < 0.4, "wall time {} s for {} s of hover and flight", r.timing.wall_seconds, sc.vehicle.hover_time + r.flight_time);
}

#[test]
fn a_failed_plan_makes_the_vehicle_hold_and_is_recorded() {
    let mut sc = scenario("paper-five-obstacles");
    sc.runtime.time_limit = 6.0;
    let r = faulty_mission(&sc, Clock::Lockstep, vec![2, 3], Duration::ZERO, Budget::simulations(300));
    let fallbacks: Vec<&StepRecord> = r.records.iter().filter(|s| s.action.is_none()).collect();
    assert_eq!(fallbacks.len(), 2, "plans 2 and 3 failed: steps 1 and 2 hold position");
    assert_eq!(r.events.iter().filter(|e| e.kind == "hover_fallback").count(), 2);
    // Holding position: the vehicle barely moves during a fallback step.
    let moved = |s: &StepRecord| {
        let before = r.records[s.index - 1].true_pose.unwrap();
        let after = s.true_pose.unwrap();
        (after[0] - before[0]).hypot(after[1] - before[1])
    };
    assert!(fallbacks.iter().all(|s| moved(s) < 0.45), "it decelerates from at most 0.6 m/s and holds");
    assert!(r.records.iter().skip(3).any(|s| s.action.is_some()), "planning resumes");
}

#[test]
fn realtime_plans_arrive_by_the_deadline_or_the_vehicle_hovers() {
    let mut sc = scenario("paper-five-obstacles");
    // The first plan is made during the hover, which must outlast it.
    sc.vehicle.hover_time = 0.5;
    sc.runtime.time_limit = 2.0;
    // Plans with a 0.3 s budget in 1 s actions: always on time.
    let r = faulty_mission(&sc, Clock::Realtime, vec![], Duration::ZERO, Budget::time(Duration::from_millis(300)));
    assert!(r.events.iter().all(|e| e.kind != "planner_late"), "{:?}", r.events);
    assert!(r.timing.planning_seconds.iter().all(|t| *t < 0.35), "{:?}", r.timing.planning_seconds);
    // A planner that needs 1.3 s per plan misses every deadline: recorded, vehicle hovering.
    let r = faulty_mission(&sc, Clock::Realtime, vec![], Duration::from_millis(1300), Budget::simulations(50));
    assert!(r.events.iter().any(|e| e.kind == "planner_late"), "{:?}", r.events);
}

/// The simulator, noting at every tick how far the mission time it has been given (the sum of
/// the ticks' periods) is from the wall-clock time since the first tick.
struct Stopwatch {
    sim: SimVehicle,
    first: Option<std::time::Instant>,
    time: f64,
    worst: f64,
}

impl VehicleDriver for Stopwatch {
    fn send(&mut self, command: &crate::vehicle::Command) -> Result<(), DriverError> {
        self.sim.send(command)
    }
    fn tick(&mut self, dt: f64) -> Result<SensorReadings, DriverError> {
        let first = *self.first.get_or_insert_with(std::time::Instant::now);
        self.time += dt;
        // The first tick ends dt after the take-off: the mission time is one period ahead.
        self.worst = self.worst.max((self.time - dt - first.elapsed().as_secs_f64()).abs());
        self.sim.tick(dt)
    }
    fn truth(&self) -> Option<crate::vehicle::TruePose> {
        self.sim.truth()
    }
    fn event(&self) -> Option<VehicleEvent> {
        self.sim.event()
    }
}

#[test]
fn a_late_planner_is_waited_for_in_hover_with_mission_time_on_the_wall_clock() {
    let mut sc = scenario("paper-five-obstacles");
    sc.vehicle.hover_time = 0.5;
    sc.runtime.time_limit = 3.0;
    let target = [5.0, 6.0, 0.15];
    let model = Arc::new(UavModel::with_target(&sc, target).unwrap());
    let sim = SimVehicle::new(&sc, model.clone(), sc.uav.start, sc.uav.heading_deg.to_radians(), target, 1);
    let mut vehicle = Stopwatch { sim, first: None, time: 0.0, worst: 0.0 };
    let budget = Budget::simulations(50);
    let inner = Pomcp::new(model.clone(), PomcpConfig::from_settings(&planner_settings(&sc, budget, 1, 2))).unwrap();
    // Every plan takes 1.4 s in 1 s actions (and 0.5 s of hover): each is late by 0.4 s or more.
    let mut solver = Faulty { sleep: Duration::from_millis(1400), ..Faulty::new(inner) };
    let r = Mission::new(&sc, model, &mut vehicle, Clock::Realtime, 1, "pomcp", Some(target)).with_budget(budget).fly(&mut solver);
    let late: Vec<&EventRecord> = r.events.iter().filter(|e| e.kind == "planner_late").collect();
    assert!(late.len() >= 2, "{:?}", r.events);
    assert!(r.timing.planner_slack_seconds.iter().all(|s| *s < -0.3), "{:?}", r.timing.planner_slack_seconds);
    // Mission time kept to the wall clock at every tick while the vehicle hovered waiting (it
    // ran seconds ahead when the wait was paced from the moment the answer was due).
    assert!(vehicle.worst < 0.2, "mission time was {} s off the wall clock", vehicle.worst);
    // Never ahead of it at the end either (the end waits for the plan in progress, up to 1.4 s).
    let flown = sc.vehicle.hover_time + r.flight_time;
    assert!(r.timing.wall_seconds > flown - 0.2, "wall {} s, mission {flown} s", r.timing.wall_seconds);
    // A step whose plan is late lasts until the answer, 1.4 s of mission time or more.
    let starts: Vec<f64> = r.records.iter().map(|s| s.time).collect();
    assert!(starts.windows(2).all(|w| w[1] - w[0] > 1.3), "{starts:?}");
    // The overruns widen the margin up to half the action, no further: measured from a stop
    // that came before the search began, the margin fed itself (2.0, 4.8, 10.4 s here, and on
    // PX4 past a day within a minute, which ended the mission on an error).
    let margins = &r.timing.planning_margin_seconds;
    assert!(margins.len() >= 3 && margins.iter().all(|m| *m <= 0.5 * sc.actions.duration + 1e-9), "{margins:?}");
}

#[test]
fn one_slow_answer_widens_the_margin_for_the_window_only() {
    // The second plan sleeps 1.4 s in 1 s actions: it answers about 0.45 s after its stop, so
    // the next three searches stop half the action early (twice that, capped); then the
    // margin is the scenario's again, the prompt answers' overruns being milliseconds.
    let mut sc = scenario("paper-five-obstacles");
    (sc.vehicle.hover_time, sc.runtime.time_limit, sc.runtime.overrun_window) = (0.5, 6.0, 3);
    let r = faulty_mission_with(&sc, Clock::Realtime, Budget::simulations(50), |f| Faulty { slow_on: (vec![2], Duration::from_millis(1400)), ..f });
    let margins = &r.timing.planning_margin_seconds;
    assert!(margins.len() >= 7, "{margins:?} ({:?})", r.events);
    let half = 0.5 * sc.actions.duration;
    assert!(margins[..2].iter().all(|m| *m < 0.2), "before the slow answer: {margins:?}");
    assert!(margins[2..5].iter().all(|m| (m - half).abs() < 1e-9), "the window after it: {margins:?}");
    assert!(margins[5..].iter().all(|m| *m < 0.2), "after the window: {margins:?}");
}

#[test]
fn a_search_budget_as_long_as_the_action_still_answers_in_time() {
    let mut sc = scenario("paper-five-obstacles");
    sc.vehicle.hover_time = 1.0;
    sc.runtime.time_limit = 3.0;
    // The shipped setting: planning time = action duration. The search stops the margin
    // before the action ends, the belief update of the step before included.
    let budget = Budget::time(Duration::from_secs_f64(sc.actions.duration));
    let r = faulty_mission(&sc, Clock::Realtime, vec![], Duration::ZERO, budget);
    assert!(r.steps >= 2);
    assert!(r.events.iter().all(|e| e.kind != "planner_late"), "{:?}", r.events);
    let slack = &r.timing.planner_slack_seconds;
    assert_eq!(slack.len(), r.timing.planning_margin_seconds.len());
    assert!(slack.iter().all(|s| *s >= 0.0 && *s < 0.5), "{slack:?}");
    assert!(r.timing.planning_margin_seconds.iter().all(|m| *m >= sc.runtime.planning_margin), "{:?}", r.timing.planning_margin_seconds);
}

/// Flies the vehicle under the controller toward `reference` for `seconds`, with the
/// observation module following the sensors; returns the largest horizontal estimation error
/// and the error at the end.
fn fly_open_loop(sc: &Scenario, reference: crate::vehicle::Reference, seconds: f64, seed: u64) -> (f64, f64, usize) {
    let target = [0.5, -2.5, 0.15];
    let model = Arc::new(UavModel::with_target(sc, target).unwrap());
    let heading = sc.uav.heading_deg.to_radians();
    let mut vehicle = SimVehicle::new(sc, model, sc.uav.start, heading, target, seed);
    let mut controller = crate::control::MotionController::new(&sc.control);
    let mut observer = ObservationModule::new(sc.uav.start, heading);
    let dt = 1.0 / sc.runtime.rate;
    let mut readings = vehicle.tick(dt).unwrap();
    let mut worst: f64 = 0.0;
    let mut last = 0.0;
    for _ in 0..(seconds / dt) as usize {
        let m = crate::control::Measured { forward_velocity: readings.forward_velocity, lateral_velocity: readings.lateral_velocity, heading: readings.heading, altitude: readings.altitude };
        vehicle.send(&controller.command(&reference, &m, dt)).unwrap();
        readings = vehicle.tick(dt).unwrap();
        observer.update(&readings, dt);
        let (t, e) = (vehicle.truth().unwrap().position, observer.estimate().position);
        last = (t[0] - e[0]).hypot(t[1] - e[1]);
        worst = worst.max(last);
        if vehicle.event().is_some() {
            break;
        }
    }
    (worst, last, observer.fixes())
}

#[test]
fn dead_reckoning_follows_the_true_path_within_the_sensor_drift() {
    let sc = scenario("paper-five-obstacles");
    let heading = sc.uav.heading_deg.to_radians();
    // 8 s of hover then drift-free reckoning errors come from the optical-flow bias (sd 0.01 m/s)
    // and white noise (sd 0.05 m/s per 10 ms sample): over 8 s, a few centimetres.
    for seed in 0..5 {
        let hold = crate::vehicle::Reference { forward_velocity: 0.0, lateral_velocity: 0.0, heading, altitude: 0.7 };
        let (worst, _, _) = fly_open_loop(&sc, hold, 8.0, seed);
        assert!(worst < 0.4, "seed {seed}: {worst} m");
    }
    let mut noiseless = sc.clone();
    noiseless.sensors = crate::scenario::Sensors::perfect();
    let fly = crate::vehicle::Reference { forward_velocity: 0.0, lateral_velocity: -0.4, heading, altitude: 0.7 };
    let (worst, _, _) = fly_open_loop(&noiseless, fly, 3.0, 1);
    assert!(worst < 1e-2, "perfect sensors: Eq. (4) tracks the truth to the integration error, {worst} m");
}

#[test]
fn tag_fixes_correct_the_drift() {
    let mut sc = scenario("paper-four-obstacles-tags");
    // Strong optical-flow bias, so that the drift is large before the tag comes into view.
    sc.sensors.velocity_bias_sd = 0.1;
    let heading = sc.uav.heading_deg.to_radians();
    // Creep towards T1's tag (3.0, 1.9, 0.8) at 0.2 m/s for 4 s from (3.0, 0.55): in range at
    // y ≈ 0.9, and the vehicle stops short of the obstacle's face.
    let creep = crate::vehicle::Reference { forward_velocity: 0.2, lateral_velocity: 0.0, heading, altitude: 0.7 };
    let (worst, last, fixes) = fly_open_loop(&sc, creep, 4.0, 3);
    assert!(fixes > 0, "the tag was read");
    assert!(last < 0.1, "after the fix the error is the tag's (sd 0.03 m): {last}");
    assert!(worst > last, "before the fix the bias had made it larger: {worst}");
}

#[test]
fn scheduled_changes_reach_the_world_and_the_planner() {
    // A full-height wall segment appears 1 s into the flight between the start and the target
    // beside it (5.0, 1.0): both solvers must notice it and fly round one of its ends.
    let text = format!(
        "{}\n[[changes]]\ntime = 1.0\nkind = \"add_obstacle\"\nname = \"wall\"\nmin = [3.9, 0.4, 0.0]\nmax = [4.1, 1.6, 2.2]\n",
        builtin("paper-five-obstacles").unwrap()
    );
    let sc = Scenario::from_toml(&text, "wall").unwrap();
    for solver in [SolverKind::Abt, SolverKind::Pomcp] {
        let options = SimulationOptions { solver, budget: Some(Budget::simulations(3000)), threads: 1, seed: 2, clock: Clock::Lockstep };
        let r = simulate(&sc, [5.0, 1.0, 0.15], &options).unwrap();
        let changes: Vec<&EventRecord> = r.events.iter().filter(|e| e.kind == "environment_change").collect();
        assert_eq!(changes.len(), 1, "{:?}", r.events);
        assert!(changes[0].time > 1.0 - 1e-6 && changes[0].time < 2.01, "{:?}", changes[0]);
        assert_ne!(r.outcome, Outcome::Collision, "{solver:?} flew into the new wall");
        // The world has the wall: no true pose after the change is inside it.
        let inside = |p: &[f64; 4]| p[0] > 3.6 && p[0] < 4.4 && p[1] > 0.1 && p[1] < 1.9;
        assert!(r.trajectory.true_pose.iter().all(|p| !inside(p)), "{solver:?}");
    }
}

#[test]
fn the_scenario_chooses_how_abt_meets_a_change() {
    use crate::solvers::ChangeHandling;
    let handling = |extra: &str| {
        let sc = Scenario::from_toml(&format!("{}\n{extra}", builtin("paper-five-obstacles").unwrap()), "t").unwrap();
        AbtConfig::from_settings(&planner_settings(&sc, Budget::simulations(10), 1, 0)).changes
    };
    assert_eq!(handling(""), ChangeHandling::Auto);
    assert_eq!(handling("[planner]\non_change = \"reset\""), ChangeHandling::Reset);
    assert_eq!(handling("[planner]\non_change = \"revise\""), ChangeHandling::Revise);
}

/// The simulator behind a link that goes silent between two times, a tag fix that puts the
/// estimate at a chosen place, an operator who aborts, or a driver that fails at a chosen time
/// (times in seconds since take-off, hover included).
struct FaultyLink {
    sim: SimVehicle,
    time: f64,
    silent: Option<(f64, f64)>,
    /// When the velocity readings are stale, the link alive.
    stale: Option<(f64, f64)>,
    false_fix: Option<(f64, Vec3)>,
    abort: Option<(f64, Arc<AtomicBool>)>,
    broken: Option<f64>,
    /// How far the vehicle drifted before the mission's clock started (its take-off).
    moved: [f64; 2],
    /// Added to the flow's body velocities (forward, left; m/s): a biased velocity estimate.
    flow_offset: [f64; 2],
    landed: bool,
}

impl FaultyLink {
    fn new(sim: SimVehicle) -> Self {
        Self { sim, time: 0.0, silent: None, stale: None, false_fix: None, abort: None, broken: None, moved: [0.0; 2], flow_offset: [0.0; 2], landed: false }
    }
}

impl VehicleDriver for FaultyLink {
    fn send(&mut self, command: &crate::vehicle::Command) -> Result<(), DriverError> {
        self.sim.send(command)
    }
    fn tick(&mut self, dt: f64) -> Result<SensorReadings, DriverError> {
        self.time += dt;
        if self.broken.is_some_and(|at| self.time >= at) {
            return Err(DriverError::Failed("the flow sensor stopped answering".into()));
        }
        let mut readings = self.sim.tick(dt)?;
        readings.forward_velocity += self.flow_offset[0];
        readings.lateral_velocity += self.flow_offset[1];
        if let Some((at, position)) = self.false_fix
            && self.time >= at
        {
            readings.tag_fix = Some(crate::vehicle::TagFix { tag: 1, position, pose: None });
        }
        if let Some((at, flag)) = &self.abort
            && self.time >= *at
        {
            flag.store(true, Ordering::Relaxed);
        }
        Ok(readings)
    }
    fn truth(&self) -> Option<crate::vehicle::TruePose> {
        self.sim.truth()
    }
    fn event(&self) -> Option<VehicleEvent> {
        self.sim.event()
    }
    fn link_silence(&self) -> Option<f64> {
        Some(match self.silent {
            Some((from, until)) if self.time >= from && self.time < until => self.time - from,
            _ => 0.0,
        })
    }
    fn telemetry_stale(&self) -> bool {
        self.stale.is_some_and(|(from, until)| self.time >= from && self.time < until)
    }
    fn land(&mut self) -> Result<(), DriverError> {
        self.landed = true;
        Ok(())
    }
    fn moved_before_start(&self) -> [f64; 2] {
        self.moved
    }
}

fn failsafe_mission(sc: &Scenario, edit: impl FnOnce(&mut FaultyLink)) -> (MissionRecord, bool) {
    let target = [5.0, 6.0, 0.15];
    let model = Arc::new(UavModel::with_target(sc, target).unwrap());
    let sim = SimVehicle::new(sc, model.clone(), sc.uav.start, sc.uav.heading_deg.to_radians(), target, 1);
    let mut link = FaultyLink::new(sim);
    edit(&mut link);
    let flag = link.abort.as_ref().map_or_else(|| Arc::new(AtomicBool::new(false)), |(_, f)| f.clone());
    let mut solver = Pomcp::new(model.clone(), PomcpConfig::from_settings(&planner_settings(sc, Budget::simulations(300), 1, 2))).unwrap();
    let r = Mission::new(sc, model, &mut link, Clock::Lockstep, 1, "pomcp", Some(target)).with_abort(flag).fly(&mut solver);
    (r, link.landed)
}

fn kinds(r: &MissionRecord) -> Vec<&str> {
    r.events.iter().map(|e| e.kind.as_str()).collect()
}

#[test]
fn a_silent_link_holds_then_lands() {
    let sc = scenario("paper-five-obstacles");
    // Hover 5 s, the link goes silent 2 s into the flight and stays so.
    let (r, landed) = failsafe_mission(&sc, |l| l.silent = Some((7.0, f64::INFINITY)));
    assert_eq!(r.outcome, Outcome::LinkLost);
    assert_eq!(kinds(&r), ["link_hold", "link_lost", "land"]);
    let (hold, lost) = (r.events[0].time, r.events[1].time);
    // link_hold_after 2 s, link_land_after 5 s of silence from 2 s of flight.
    assert!((hold - 4.0).abs() < 0.02 && (lost - 7.0).abs() < 0.02, "{:?}", r.events);
    assert!(landed, "the driver was told to land");
    // No new action starts while the link is silent.
    assert!(r.records.iter().filter(|s| s.time > hold + 1e-9).all(|s| s.action.is_none()), "{:?}", r.records.iter().map(|s| (s.time, s.action)).collect::<Vec<_>>());
    // Holding: the vehicle ends close to where the hold began.
    let at = |t: f64| r.trajectory.true_pose[r.trajectory.time.iter().position(|x| *x >= t + 5.0).unwrap()];
    let (a, b) = (at(hold + 1.0), at(lost - 0.1));
    assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 0.2, "{a:?} → {b:?}");
}

#[test]
fn stale_telemetry_on_a_live_link_is_recorded_and_the_mission_goes_on() {
    let sc = scenario("paper-five-obstacles");
    // Hover 5 s; the readings stop 1 s into the flight for 1.5 s.
    let (r, _) = failsafe_mission(&sc, |l| l.stale = Some((6.0, 7.5)));
    assert_eq!(r.outcome, Outcome::Detected, "{:?}", r.events);
    assert_eq!(kinds(&r), ["telemetry_stale", "telemetry_restored"]);
    assert!((r.events[0].time - 1.0).abs() < 0.02 && (r.events[1].time - 2.5).abs() < 0.02, "{:?}", r.events);
}

#[test]
fn a_silent_link_stales_the_telemetry_then_holds() {
    let sc = scenario("paper-five-obstacles");
    let (r, _) = failsafe_mission(&sc, |l| {
        l.silent = Some((7.0, f64::INFINITY));
        l.stale = Some((7.5, f64::INFINITY));
    });
    // The readings stop 0.5 s after the heartbeats, as a dead autopilot's do; no restoration
    // is claimed at the hold.
    assert_eq!(kinds(&r), ["telemetry_stale", "link_hold", "link_lost", "land"], "{:?}", r.events);
}

#[test]
fn staleness_during_a_hold_is_not_news_and_is_judged_again_after_it() {
    let sc = scenario("paper-five-obstacles");
    // Silent from 2 s of flight to 5 s: held from 4 s, restored at 5 s.
    let silent = Some((7.0, 10.0));
    // Readings stale from 4.5 s to 4.8 s: inside the hold, nothing to record.
    let (r, _) = failsafe_mission(&sc, |l| (l.silent, l.stale) = (silent, Some((9.5, 9.8))));
    assert_eq!(kinds(&r), ["link_hold", "link_restored"], "{:?}", r.events);
    // Stale from 4.5 s to 6 s: after the restoration the readings are still stale, which is news.
    let (r, _) = failsafe_mission(&sc, |l| (l.silent, l.stale) = (silent, Some((9.5, 11.0))));
    assert_eq!(kinds(&r), ["link_hold", "link_restored", "telemetry_stale", "telemetry_restored"], "{:?}", r.events);
    let times: Vec<f64> = r.events.iter().map(|e| e.time).collect();
    assert!([4.0, 5.0, 5.0, 6.0].iter().zip(&times).all(|(want, got)| (want - got).abs() < 0.02), "{times:?}");
}

#[test]
fn a_link_back_in_time_resumes_the_mission() {
    let mut sc = scenario("paper-five-obstacles");
    sc.runtime.time_limit = 8.0;
    let (r, landed) = failsafe_mission(&sc, |l| l.silent = Some((6.0, 8.5)));
    assert_eq!(kinds(&r)[..2], ["link_hold", "link_restored"]);
    assert_ne!(r.outcome, Outcome::LinkLost);
    // Landed at the end of the mission, as every flight is, not by the link failsafe.
    assert!(landed && !kinds(&r).contains(&"land"), "{:?}", r.events);
    let restored = r.events[1].time;
    assert!(r.records.iter().any(|s| s.time > restored && s.action.is_some()), "actions resume");
}

#[test]
fn the_geofence_lands_on_the_estimated_position() {
    let sc = scenario("paper-five-obstacles");
    // A tag fix 0.6 m beyond the region's −x wall (margin 0.5 m) 1 s into the flight.
    let (r, landed) = failsafe_mission(&sc, |l| l.false_fix = Some((6.0, [-0.6, 1.0, 0.7])));
    assert_eq!(r.outcome, Outcome::Geofence);
    assert_eq!(kinds(&r), ["geofence", "land"]);
    assert!((r.flight_time - 1.0).abs() < 0.02 && landed);
    // Within the margin nothing happens.
    let (r, _) = failsafe_mission(&sc, |l| l.false_fix = Some((6.0, [-0.4, 1.0, 0.7])));
    assert!(!kinds(&r).contains(&"geofence"), "{:?}", r.events);
}

#[test]
fn an_operator_abort_lands() {
    let sc = scenario("paper-five-obstacles");
    let (r, landed) = failsafe_mission(&sc, |l| l.abort = Some((6.5, Arc::new(AtomicBool::new(false)))));
    assert_eq!(r.outcome, Outcome::Aborted);
    assert_eq!(kinds(&r), ["aborted", "land"]);
    assert!((r.flight_time - 1.5).abs() < 0.02 && landed);
    assert_eq!(Outcome::Aborted.name(), "aborted");
}

#[test]
fn the_dead_reckoning_starts_where_the_take_off_left_the_vehicle() {
    // An autopilot's take-off drifted the vehicle 0.4 m east and 0.2 m south of its place (its
    // own estimate says so) before the mission's clock started.
    let sc = scenario("paper-five-obstacles");
    let moved = [0.4, -0.2];
    let target = [5.0, 6.0, 0.15];
    let model = Arc::new(UavModel::with_target(&sc, target).unwrap());
    let placed = [sc.uav.start[0] + moved[0], sc.uav.start[1] + moved[1], sc.uav.start[2]];
    let mut link = FaultyLink::new(SimVehicle::new(&sc, model.clone(), placed, sc.uav.heading_deg.to_radians(), target, 1));
    link.moved = moved;
    let mut solver = Pomcp::new(model.clone(), PomcpConfig::from_settings(&planner_settings(&sc, Budget::simulations(300), 1, 2))).unwrap();
    let r = Mission::new(&sc, model, &mut link, Clock::Lockstep, 1, "pomcp", Some(target)).fly(&mut solver);
    assert_eq!(r.takeoff_drift, moved, "the record says how far the take-off moved it");
    let (truth, estimate) = (r.trajectory.true_pose[0], r.trajectory.estimated_pose[0]);
    assert!((estimate[0] - placed[0]).abs() < 0.02 && (estimate[1] - placed[1]).abs() < 0.02, "{estimate:?}");
    assert!((truth[0] - estimate[0]).hypot(truth[1] - estimate[1]) < 0.02, "truth {truth:?}, estimate {estimate:?}");
    // The belief followed: the first step's particles are centred on the vehicle, not its place.
    let uav = &r.records[0].belief.uav;
    let mean = [0, 1].map(|i| uav.iter().map(|p| p[i]).sum::<f64>() / uav.len() as f64);
    assert!((mean[0] - placed[0]).hypot(mean[1] - placed[1]) < 0.1, "{mean:?}");
}

#[test]
fn position_fixes_hold_the_estimate_a_biased_flow_would_drift_off() {
    // PX4 SIH's velocity estimate ran 0.1 m/s off the truth for tens of seconds while its GNSS
    // position stayed within 0.3 m. Here the flow reads 0.1 m/s slow, so the vehicle, holding
    // the measured speed, flies faster than the model. With the position as a fix in every
    // reading the estimate stays within its accuracy and the belief follows it; on the flow
    // alone it drifts away.
    let target = [5.0, 6.0, 0.15];
    let fly = |position_sd: Option<f64>| {
        let mut sc = scenario("paper-five-obstacles");
        sc.sensors.position_sd = position_sd;
        let model = Arc::new(UavModel::with_target(&sc, target).unwrap());
        let mut link = FaultyLink::new(SimVehicle::new(&sc, model.clone(), sc.uav.start, sc.uav.heading_deg.to_radians(), target, 1));
        link.flow_offset = [-0.1, 0.0];
        let mut solver = Pomcp::new(model.clone(), PomcpConfig::from_settings(&planner_settings(&sc, Budget::simulations(1000), 1, 2))).unwrap();
        Mission::new(&sc, model.clone(), &mut link, Clock::Lockstep, 1, "pomcp", Some(target)).fly(&mut solver)
    };
    let worst_error = |r: &MissionRecord| r.trajectory.true_pose.iter().zip(&r.trajectory.estimated_pose).map(|(t, e)| (t[0] - e[0]).hypot(t[1] - e[1])).fold(0.0, f64::max);
    let aided = fly(Some(0.1));
    assert_eq!(aided.outcome, Outcome::Detected, "{:?}", aided.events);
    // Each reading's fix is 0.1 m off per axis (sd), wandering over 10 s: the worst over the
    // flight is within about 4 sd.
    assert!(worst_error(&aided) < 0.5, "{} m", worst_error(&aided));
    assert!(!kinds(&aided).contains(&"hover_fallback"), "the belief followed every fix: {:?}", aided.events);
    let dead_reckoned = fly(None);
    assert!(worst_error(&dead_reckoned) > 0.05 * dead_reckoned.flight_time, "{} m in {} s", worst_error(&dead_reckoned), dead_reckoned.flight_time);
}

#[test]
fn a_driver_failing_mid_flight_lands_and_keeps_the_record() {
    let sc = scenario("paper-five-obstacles");
    let at = sc.vehicle.hover_time + 2.5;
    let (r, landed) = failsafe_mission(&sc, |l| l.broken = Some(at));
    assert_eq!(r.outcome, Outcome::Failed);
    assert_eq!(kinds(&r), ["failed", "land"]);
    assert_eq!(r.events[0].detail, "vehicle driver failed: the flow sensor stopped answering");
    // The steps that ended before the failure are in the record, and the one it cut short,
    // with the pose where the failure left the vehicle.
    assert!(landed && r.steps == 3 && (r.flight_time - 2.5).abs() < 0.02, "{} steps, {} s", r.steps, r.flight_time);
    let cut = r.records.last().unwrap();
    assert!((cut.time - 2.0).abs() < 0.02 && cut.action.is_some(), "{} s, {}", cut.time, cut.action_name);
    let last = r.trajectory.estimated_pose.last().unwrap();
    assert!((cut.estimated_pose[1] - last[1]).abs() < 0.01, "the cut step ends where the flight did: {:?}, {last:?}", cut.estimated_pose);
}

#[test]
fn a_planning_time_no_duration_holds_is_an_error_not_a_panic() {
    // A scenario built in code skips the file's validation; the conversion still checks.
    let mut sc = scenario("paper-five-obstacles");
    sc.planner.planning_time = 1e300;
    let options = SimulationOptions { budget: None, ..lockstep(0, 1) };
    let e = simulate(&sc, [5.0, 1.0, 0.15], &options).unwrap_err();
    assert!(e.to_string().starts_with("planner.planning_time must be a positive number of seconds"), "{e}");
}

/// An autopilot that flies the references itself, exactly, and whose hover drifts: during the
/// first `hover` seconds its flow reads `drift` (body frame: forward, left) on top of them.
struct DriftingHover {
    time: f64,
    hover: f64,
    drift: [f64; 2],
    reference: crate::vehicle::Reference,
}

impl VehicleDriver for DriftingHover {
    fn send(&mut self, command: &crate::vehicle::Command) -> Result<(), DriverError> {
        self.reference = command.reference;
        Ok(())
    }
    fn tick(&mut self, dt: f64) -> Result<SensorReadings, DriverError> {
        self.time += dt;
        let [forward, left] = if self.time <= self.hover { self.drift } else { [0.0; 2] };
        let r = &self.reference;
        Ok(SensorReadings { forward_velocity: r.forward_velocity + forward, lateral_velocity: r.lateral_velocity + left, heading: r.heading, altitude: r.altitude, ..SensorReadings::default() })
    }
    fn truth(&self) -> Option<crate::vehicle::TruePose> {
        None
    }
    fn event(&self) -> Option<VehicleEvent> {
        None
    }
}

#[test]
fn a_hover_that_moves_the_estimate_moves_the_belief() {
    // ArduCopter SITL's hover moved the estimate about 5 cm (to y = 0.60 from uav.start's 0.55):
    // the first observation's cell was then one no particle's dead reckoning reaches, and the
    // belief emptied after the first action (hover_fallback), with either solver. Here the hover
    // drifts 1.2 cm/s forward (+y) for 5 s: the estimate ends 6 cm ahead, in the next row.
    let mut sc = scenario("paper-five-obstacles");
    sc.runtime.time_limit = 3.0;
    let target = [5.0, 1.0, 0.15];
    let model = Arc::new(UavModel::with_target(&sc, target).unwrap());
    let settings = planner_settings(&sc, Budget::simulations(300), 1, 2);
    let heading = sc.uav.heading_deg.to_radians();
    let reference = crate::vehicle::Reference { forward_velocity: 0.0, lateral_velocity: 0.0, heading, altitude: sc.uav.start[2] };
    let fly = |solver: &mut dyn FnMut(&mut DriftingHover) -> MissionRecord| solver(&mut DriftingHover { time: 0.0, hover: sc.vehicle.hover_time, drift: [0.012, 0.0], reference });
    let abt = fly(&mut |vehicle| {
        let mut solver = crate::solvers::Abt::new(model.clone(), AbtConfig::from_settings(&settings)).unwrap();
        Mission::new(&sc, model.clone(), vehicle, Clock::Lockstep, 1, "abt", None).fly(&mut solver)
    });
    let pomcp = fly(&mut |vehicle| {
        let mut solver = Pomcp::new(model.clone(), PomcpConfig::from_settings(&settings)).unwrap();
        Mission::new(&sc, model.clone(), vehicle, Clock::Lockstep, 1, "pomcp", None).fly(&mut solver)
    });
    for r in [&abt, &pomcp] {
        let predicted = r.records[0].predicted_pose.unwrap();
        assert!(predicted[1] > 0.6, "{}: the hover's drift is in the first prediction: {predicted:?}", r.solver);
        assert!(!kinds(r).contains(&"hover_fallback"), "{} {:?}", r.solver, r.events);
        assert!(r.records[1].update.is_some_and(|u| u.particles > 0), "{}: {:?}", r.solver, r.records[1].update);
    }
}

#[test]
fn the_belief_follows_every_flight_that_read_a_tag() {
    // A fix read while action j flew, the camera reading no tag as j + 1 starts, reaches the
    // belief in the planner's job of action j + 1, whose update step j + 2 records: a belief
    // filtered afresh from the fix (no tree node reused). (A tag read as an action starts is
    // the planner's observation: the model's step follows it.)
    let text = format!("{}\n[sensors]\nvelocity_bias_sd = 0.03\n", include_str!("../../../../scenarios/tag-seeking-narrow-gap.toml"));
    let sc = Scenario::from_toml(&text, "tag-seeking").unwrap();
    let r = simulate(&sc, sc.target.locations[0], &lockstep(1, 3000)).unwrap();
    let untagged_start = |k: usize| r.records.get(k).and_then(|s| s.observation.as_ref()).is_some_and(|o| o.tag.is_none());
    let flights: Vec<usize> = r.records.iter().filter(|s| s.tag_fixes > 0 && untagged_start(s.index + 1)).map(|s| s.index).collect();
    assert!(!flights.is_empty());
    for j in flights {
        let Some(followed) = r.records.get(j + 2) else { continue };
        let u = followed.update.unwrap_or_else(|| panic!("step {}: no update", j + 2));
        assert!(!u.node_in_tree && u.reused == 0 && u.rejection == u.particles, "the fixes of action {j} not followed: {u:?}");
    }
}

/// The belief the planner plans from holds the truth as a consistent filter does, in missions
/// that read tags and reverse: 16 flights of `paper-four-obstacles-tags` at a 0.01 m/s bias.
/// Placed at the predicted estimate with the prediction's measured error, the truth lies inside
/// its 95% region on 85–99% of the steps and the mean NEES is near 2 (98% and 1.66 here, over
/// about 150 steps; with the former 0.04 m prediction noise, 1.11 and 100%; with reversals flown
/// by the unit step's response, 4.7). The NEES band is the chi-square one for the mean of 2-dof
/// NEES over the about 50 independent steps these correlated ones amount to: 2 ± 2·√(4/50).
#[test]
fn missions_plan_from_a_consistent_belief() {
    let mut sc = scenario("paper-four-obstacles-tags");
    sc.sensors.velocity_bias_sd = 0.01;
    let (mut steps, mut inside, mut nees) = (0.0, 0.0, 0.0);
    for seed in 0..16 {
        let r = simulate(&sc, sc.target.locations[0], &lockstep(seed, 1500)).unwrap();
        let n = r.records.iter().filter(|s| s.consistency.is_some()).count() as f64;
        steps += n;
        inside += n * r.belief_coverage_95.unwrap();
        nees += n * r.belief_nees_mean.unwrap();
    }
    let (coverage, nees) = (inside / steps, nees / steps);
    assert!((0.85..=0.99).contains(&coverage) && (1.45..=2.55).contains(&nees), "coverage {coverage}, NEES {nees} over {steps} steps");
}
