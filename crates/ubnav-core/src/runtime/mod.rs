//! The mission runtime (paper Section 3, Figure 1): the vehicle driver and the observation
//! module at `runtime.rate`, the motion control module at `control.rate`, and the on-line POMDP
//! module once per action with the planning time `T_P` of the solver's budget.
//!
//! The planner works one action ahead, as in Section 3.3: while action `a_k` executes, the
//! belief is advanced with the observation of the pose predicted for the end of `a_k` and
//! `a_{k+1}` is planned, so it is ready when `a_k` ends. Two clocks:
//! - [`Clock::Lockstep`]: simulated time stands still while the planner runs, then the vehicle
//!   flies the action as fast as the CPU allows; with a simulation budget every run with the
//!   same seed is identical.
//! - [`Clock::Realtime`]: the planner runs in its own thread while the 100 Hz loop is paced by
//!   the wall clock from the take-off, so mission time is elapsed wall-clock time throughout;
//!   the search stops `runtime.planning_margin` (or twice the worst overrun among the latest
//!   `runtime.overrun_window` answers, if more, up to half the action) before the action
//!   ends, and an answer that is still late makes the vehicle hover, time passing 1:1, until
//!   it comes; the event is recorded.
//!
//! Failsafes, the same for every driver, each recorded as an event: a silent link holds
//! position and starts no new action, then lands (`link_lost`); the estimated position leaving
//! the flying region by more than the geofence margin lands (`geofence`); an operator abort lands
//! (`aborted`); a late planner hovers (`planner_late`); a pilot taking the vehicle over ends the
//! mission without another command (`preempted`). An error mid-flight (a driver or camera that
//! fails) lands and ends the mission as `failed`, the event saying which.
//! Every other mission ends with the vehicle told to land; a landing command that cannot be
//! sent is recorded (`land_failed`), never lost with the record.

pub mod consistency;
mod observer;
mod record;
mod simulate;

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

pub use observer::{EventAt, MissionObserver, MissionStart, ObserverError, Sample, StepEnded, StepStarted, WorldChanged};
pub use record::*;
pub use simulate::{SimulationOptions, fly, planner_settings, simulate, simulate_observed, simulate_seen};

use crate::belief::{ParticleBelief, UpdateStats};
use crate::error::ModelError;
use crate::control::{Measured, MotionController};
use crate::geometry::{Aabb, Vec3};
use crate::models::uav::{UavModel, UavObservation, UavState};
use crate::observation::{Estimate, ObservationModule, belief_after_fix, belief_after_missed_fix, belief_after_position_fix, belief_at_estimate};
use crate::pomdp::{ActionId, Pomdp};
use crate::rng;
use crate::scenario::{Change, Scenario, ScheduledChange};
use crate::solvers::search::derive_seed;
use crate::solvers::{AdaptiveSolver, Budget, OnlineSolver, Plan, SolverError, UpdateReport};
use crate::vehicle::{DriverError, Reference, SensorReadings, VehicleDriver, VehicleEvent};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    Lockstep,
    Realtime,
}

#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error(transparent)]
    Driver(#[from] DriverError),
    #[error(transparent)]
    Solver(#[from] SolverError),
    #[error(transparent)]
    Scenario(#[from] crate::error::ScenarioError),
    #[error(transparent)]
    Seconds(#[from] crate::seconds::SecondsError),
}

/// What the planner thread hands back: the next plan, and how the belief followed.
type PlannerResult = Result<(Plan, Option<UpdateReport>), SolverError>;

/// A mission: one flight of one scenario with one solver and one vehicle.
pub struct Mission<'a, D: VehicleDriver> {
    scenario: &'a Scenario,
    model: Arc<UavModel>,
    driver: &'a mut D,
    controller: MotionController,
    observer: ObservationModule,
    reference: Reference,
    clock: Clock,
    seed: u64,
    dt: f64,
    control_period: f64,
    /// Simulated (or wall) time since take-off, and when the controller runs next.
    time: f64,
    next_control: f64,
    last_readings: SensorReadings,
    record: MissionRecord,
    trajectory_every: usize,
    ticks: usize,
    ended: Option<(Outcome, f64)>,
    started_at: Option<f64>,
    /// The flying region grown by the geofence margin.
    geofence: Aabb,
    /// Whether the link's silence has the vehicle holding position.
    link_hold: bool,
    /// Whether the velocity readings have stopped while the link lives (an event on each change).
    telemetry_stale: bool,
    /// Set by the operator (Ctrl-C, an abort call) to land and end the mission.
    abort: Arc<AtomicBool>,
    hook: observer::Hook<'a>,
    /// Real time: the wall-clock instant of mission time 0 (the take-off).
    epoch: Option<Instant>,
    /// The solver's budget per plan, when known: in real time its time is cut to what is left
    /// before the action ends, less the margin.
    budget: Option<Budget>,
    /// The time from the search's stop (or its start, when the stop came first) to its answer
    /// (s), for the latest `runtime.overrun_window` answers.
    overruns: VecDeque<f64>,
}

impl<'a, D: VehicleDriver> Mission<'a, D> {
    /// `true_target` is recorded when known (simulation); `seed` drives the runtime's own draws
    /// (belief snapshots, restarts).
    pub fn new(scenario: &'a Scenario, model: Arc<UavModel>, driver: &'a mut D, clock: Clock, seed: u64, solver_name: &str, true_target: Option<Vec3>) -> Self {
        let start = scenario.uav.start;
        let heading = scenario.uav.heading_deg.to_radians();
        let rate = scenario.runtime.rate;
        let mut record = MissionRecord::new(scenario, &model, solver_name, seed, clock);
        record.target = true_target;
        Self {
            scenario,
            driver,
            controller: MotionController::new(&scenario.control),
            observer: ObservationModule::new(start, heading),
            reference: Reference { forward_velocity: 0.0, lateral_velocity: 0.0, heading, altitude: start[2] },
            clock,
            seed,
            dt: 1.0 / rate,
            control_period: 1.0 / scenario.control.rate,
            time: 0.0,
            next_control: 0.0,
            last_readings: SensorReadings::default(),
            record,
            trajectory_every: ((rate / 10.0).round() as usize).max(1),
            ticks: 0,
            ended: None,
            started_at: None,
            geofence: model.region().inflated(scenario.failsafe.geofence_margin),
            link_hold: false,
            telemetry_stale: false,
            abort: Arc::new(AtomicBool::new(false)),
            hook: observer::Hook::new(None, scenario),
            epoch: None,
            budget: None,
            overruns: VecDeque::new(),
            model,
        }
    }

    /// Lets the operator abort the mission: setting `flag` lands the vehicle and ends the
    /// mission as `aborted`.
    pub fn with_abort(mut self, flag: Arc<AtomicBool>) -> Self {
        self.abort = flag;
        self
    }

    /// The solver's budget per plan, so that in real time its search is cut short of the
    /// action's end (without it the solver's own budget runs whatever the deadline).
    pub fn with_budget(mut self, budget: Budget) -> Self {
        self.budget = Some(budget);
        self
    }

    /// Streams the mission to `observer` while it flies (see [`MissionObserver`]).
    pub fn with_observer(mut self, observer: Option<&'a mut dyn MissionObserver>) -> Self {
        self.hook = observer::Hook::new(observer, self.scenario);
        self
    }

    /// Flies the mission with `solver`, whose model must be this mission's.
    pub fn fly<S>(mut self, solver: &mut S) -> MissionRecord
    where
        S: AdaptiveSolver<Change> + Send,
        S::Model: Pomdp<State = UavState, Observation = UavObservation>,
    {
        let wall = Instant::now();
        // The dead reckoning starts where the autopilot's take-off left the vehicle, read as
        // the clock starts.
        let (start, moved) = (self.scenario.uav.start, self.driver.moved_before_start());
        self.record.takeoff_drift = moved;
        if let Some(anchoring) = self.driver.frame_anchoring() {
            self.record.event(0.0, "origin_anchored", &anchoring);
        }
        self.observer = ObservationModule::new([start[0] + moved[0], start[1] + moved[1], start[2]], self.scenario.uav.heading_deg.to_radians());
        self.record.timing.takeoff_unix_ns = unix_now_ns();
        self.hook.started(&mut self.record);
        self.epoch = (self.clock == Clock::Realtime).then(Instant::now);
        // An error mid-flight (a driver, a camera, a command not sent) still ends the mission
        // with the vehicle told to land and the record kept: a lost record is the worst failure.
        if let Err(e) = self.fly_steps(solver) {
            let now = self.flight_time();
            self.record.event(now, Outcome::Failed.name(), &e.to_string());
            self.ended = self.ended.or(Some((Outcome::Failed, now)));
        }
        let (outcome, flight_time) = self.ended.expect("the steps run until the mission ends");
        self.end_flight(outcome);
        self.record.finish(outcome, flight_time, self.observer.fixes(), wall.elapsed());
        if outcome == Outcome::Detected
            && let Some(cell) = self.observer.detection()
        {
            self.record.detected_target_position = Some(self.observer.target_world_position(&self.model, cell));
        }
        self.hook.finished(&mut self.record);
        self.record
    }

    /// The take-off hover (the first plan computed meanwhile) and the steps, until the mission
    /// ends.
    fn fly_steps<S>(&mut self, solver: &mut S) -> Result<(), RuntimeError>
    where
        S: AdaptiveSolver<Change> + Send,
        S::Model: Pomdp<State = UavState, Observation = UavObservation>,
    {
        let ticks_per_action = (self.scenario.actions.duration / self.dt).round() as usize;
        let hover_ticks = (self.scenario.vehicle.hover_time / self.dt).round() as usize;
        let mut rng = rng::seeded(derive_seed(self.seed, 3));
        let budget = self.budget;
        let mut pending = self.execute(hover_ticks, |stop| plan_by(solver, budget, stop).map(|p| (p, None)))?;
        if pending.is_ok() {
            let drift = self.observer.estimate().position;
            let drift = [drift[0] - self.scenario.uav.start[0], drift[1] - self.scenario.uav.start[1]];
            follow_hover_drift(solver, drift)?;
        }
        self.started_at = Some(self.time);
        self.record.flight_start = self.time;
        let time_limit = self.scenario.runtime.time_limit;
        let mut k = 0;
        let mut changes: Vec<&ScheduledChange> = self.scenario.changes.iter().collect();
        changes.sort_by(|a, b| a.time.total_cmp(&b.time));
        let mut changes = changes.into_iter().peekable();
        let mut held_from: Option<Estimate> = None;
        while self.ended.is_none() {
            // Scheduled changes of the environment happen between actions, in the world and in
            // the planner's model alike; the solver meets them in the planning job of the action
            // held next, beside the driver's ticks (a revision can take longer than an action,
            // and a vehicle must keep receiving setpoints meanwhile).
            let mut changed = Vec::new();
            while let Some(c) = changes.next_if(|c| c.time <= self.flight_time() + 1e-9) {
                self.driver.change_environment(&c.change)?;
                Arc::make_mut(&mut self.model).change(&c.change)?;
                self.record.event(self.flight_time(), "environment_change", &format!("{:?}", c.change));
                let at = self.flight_time();
                self.hook.world_changed(&mut self.record, at, &c.change);
                changed.push(&c.change);
            }
            if let Some(from) = held_from.take()
                && pending.is_ok()
            {
                follow_hold(&self.model, solver, &from, &self.observer.estimate())?;
            }
            let (action, plan, restart) = match pending {
                Ok((plan, update)) => {
                    if let Some(u) = update {
                        self.record.note_update(k, &u);
                    }
                    if !changed.is_empty() || self.link_hold {
                        // The pending action was planned for the old world, or the link is
                        // silent: hold position for an action while the solver plans (its
                        // belief is kept).
                        (None, None, false)
                    } else {
                        (Some(plan.action), Some(plan), false)
                    }
                }
                Err(e) => {
                    self.record.event(self.flight_time(), "hover_fallback", &e.to_string());
                    (None, None, true)
                }
            };
            let predicted = self.start_action(action);
            let observation = predicted.map(|p| self.observer.observation(&self.model, &p));
            let belief = self.record.belief_snapshot(solver.belief(), &mut rng);
            let estimate = self.observer.estimate().position;
            let consistency = self.driver.truth().and_then(|t| consistency::BeliefCheck::new(solver.belief(), [t.position[0], t.position[1]], [estimate[0], estimate[1]]));
            let step = StepStart { index: k, time: self.flight_time(), action, predicted, observation, plan, belief, consistency };
            self.hook.step_started(&mut self.record, &step);
            // A camera's fix read as the action starts updates the drift model's belief with
            // the heading and accuracy its detector measured; the vehicle's position fix, with
            // its accuracy; a camera's fix read while the last action flew, with the estimate
            // it left.
            let drifts = self.model.odometry_drifts();
            let untaken = self.observer.take_fix().filter(|_| drifts);
            let fix = self.observer.fix_read().and_then(|f| f.pose).filter(|_| drifts);
            let position = self.observer.position_fix_read().filter(|_| drifts);
            let missed = untaken.filter(|_| self.observer.fix_read().is_none());
            let fixes_before = self.observer.fixes();
            let (model, mut fix_rng) = (Arc::clone(&self.model), rng::seeded(derive_seed(derive_seed(self.seed, 4), k as u64)));
            // The belief at the action's end is placed by the estimate predicted for it.
            let (placer, mut place_rng) = (Arc::clone(&self.model), rng::seeded(derive_seed(derive_seed(self.seed, 5), k as u64)));
            let end = predicted.map(|p| [p.position[0], p.position[1]]);
            let place = move |b: &ParticleBelief<UavState>| end.and_then(|at| belief_at_estimate(&placer, b, at, Some(&mut place_rng)));
            // A step cut short by an error is recorded too: the record must say what flew last.
            let executed = match (action, observation, fix, position, missed) {
                (Some(a), Some(o), Some(fix), _, _) => {
                    let solver = &mut *solver;
                    let filter = move |b: &_, n, attempts| belief_after_fix(&model, b, a, &o, &fix, n, attempts, &mut fix_rng);
                    self.execute(ticks_per_action, move |stop| follow_fix_and_plan(solver, filter, place, budget, stop))
                }
                (Some(a), Some(o), None, Some(fix), _) => {
                    let solver = &mut *solver;
                    let filter = move |b: &_, n, attempts| belief_after_position_fix(&model, b, a, &o, &fix, n, attempts, &mut fix_rng);
                    self.execute(ticks_per_action, move |stop| follow_fix_and_plan(solver, filter, place, budget, stop))
                }
                (Some(a), Some(o), None, None, Some((fix, since))) => {
                    let (solver, at) = (&mut *solver, [estimate[0], estimate[1]]);
                    let filter = move |b: &_, n, attempts| belief_after_missed_fix(&model, b, a, &o, (&fix, since), at, n, attempts, &mut fix_rng);
                    self.execute(ticks_per_action, move |stop| follow_fix_and_plan(solver, filter, place, budget, stop))
                }
                (Some(a), Some(o), None, None, None) => self.execute(ticks_per_action, |stop| follow_and_plan(solver, a, &o, place, budget, stop)),
                _ => {
                    // No action to follow: after a failure, restart the belief around the
                    // current estimate; after a change, keep it. Plan while holding position.
                    let estimate = self.observer.estimate();
                    held_from = Some(estimate);
                    let restarted = if restart { restart_belief(&self.model, solver, &estimate, &mut rng) } else { Ok(()) };
                    let solver = &mut *solver;
                    self.execute(ticks_per_action, move |stop| {
                        restarted?;
                        for change in changed {
                            solver.apply_change(change)?;
                        }
                        plan_by(solver, budget, stop).map(|p| (p, None))
                    })
                }
            };
            let reward = self.step_reward();
            let fixes = self.observer.fixes() - fixes_before;
            self.record.push_step(step, reward, self.truth_pose(), self.estimate_pose(), fixes);
            self.hook.step_ended(&mut self.record);
            pending = executed?;
            k += 1;
            if self.ended.is_none() && self.flight_time() >= time_limit {
                self.ended = Some((Outcome::Timeout, self.flight_time()));
            }
        }
        Ok(())
    }

    /// Lands the vehicle unless a pilot has it (a failsafe's landing is an event), and notes
    /// the sensor values the driver dropped.
    fn end_flight(&mut self, outcome: Outcome) {
        let now = self.flight_time();
        if outcome != Outcome::Preempted {
            let landed = self.driver.land();
            if matches!(outcome, Outcome::LinkLost | Outcome::Geofence | Outcome::Aborted | Outcome::Failed) {
                self.record.event(now, "land", outcome.name());
            }
            if let Err(e) = landed {
                self.record.event(now, "land_failed", &e.to_string());
            }
        }
        let dropped = self.driver.dropped_readings();
        if dropped > 0 {
            self.record.event(now, "readings_dropped", &format!("{dropped} sensor values from the vehicle were out of range and dropped"));
        }
    }

    fn flight_time(&self) -> f64 {
        self.time - self.started_at.unwrap_or(self.time)
    }

    /// Sets the controller's references for `action` (hold position when `None`) and returns
    /// the pose predicted for the action's end.
    fn start_action(&mut self, action: Option<ActionId>) -> Option<Estimate> {
        match action {
            Some(a) => {
                let c = self.model.command(a);
                self.reference = Reference { forward_velocity: c.forward, lateral_velocity: c.lateral, heading: c.heading, altitude: self.reference.altitude + c.climb };
                Some(self.observer.predict(&self.model, a))
            }
            None => {
                self.reference = holding(self.reference);
                None
            }
        }
    }

    /// The reward of the action just flown (Table 2), with the mission's outcome if it ended.
    fn step_reward(&self) -> f64 {
        let r = &self.scenario.rewards;
        match self.ended.map(|(o, _)| o) {
            Some(Outcome::Detected) => r.detection,
            Some(Outcome::Collision) => r.collision,
            Some(Outcome::OutOfRegion) => r.out_of_region,
            _ => r.move_cost,
        }
    }

    /// Runs `ticks` driver periods while the planner job runs (before them in lock-step, beside
    /// them in real time), and returns the job's answer. In real time the job is told when its
    /// search must stop to answer by the end of the ticks; an answer that is not in by then
    /// keeps the vehicle hovering, paced by the clock, until it is.
    fn execute<F>(&mut self, ticks: usize, job: F) -> Result<PlannerResult, RuntimeError>
    where
        F: FnOnce(Option<Instant>) -> PlannerResult + Send,
    {
        let Some(epoch) = self.epoch else {
            let answer = job(None);
            self.run_ticks(ticks)?;
            return Ok(answer);
        };
        let deadline = epoch + self.since_epoch(self.time + ticks as f64 * self.dt)?;
        // The measured widening leaves the search at least half the ticks: beyond that an
        // overrun is waited for in hover, with the event.
        let worst = self.overruns.iter().copied().fold(0.0, f64::max);
        let widened = (2.0 * worst).min(0.5 * ticks as f64 * self.dt);
        let margin = self.scenario.runtime.planning_margin.max(widened);
        let stop = deadline.checked_sub(self.since_epoch(margin)?).unwrap_or(deadline);
        let begun = Instant::now();
        std::thread::scope(|scope| {
            let handle = scope.spawn(move || {
                let answer = job(Some(stop));
                (answer, Instant::now())
            });
            self.run_ticks(ticks)?;
            // A mission that ended meanwhile does not wait for the answer to fly it.
            if !handle.is_finished() && self.ended.is_none() {
                let held = self.reference;
                self.reference = holding(held);
                while !handle.is_finished() && self.ended.is_none() {
                    self.run_ticks(1)?;
                }
                self.reference = held;
            }
            let Ok((answer, answered)) = handle.join() else {
                return Ok(Err(SolverError::InvalidConfig("the planner thread panicked".into())));
            };
            // A search told to stop before it began overran by what it took, not by the
            // margin: measured from the stop, a margin longer than the action would feed
            // itself and double with every plan.
            self.note_answer(stop.max(begun), deadline, answered, margin);
            Ok(answer)
        })
    }

    /// Records how far before its deadline a real-time answer came (negative: late, with a
    /// `planner_late` event) and the time it took after the search's stop.
    fn note_answer(&mut self, stop: Instant, deadline: Instant, answered: Instant, margin: f64) {
        let seconds = |a: Instant, b: Instant| if a >= b { (a - b).as_secs_f64() } else { -(b - a).as_secs_f64() };
        let slack = seconds(deadline, answered);
        // A scenario built in code skips the file's validation (a window of at least 1).
        while self.overruns.len() >= self.scenario.runtime.overrun_window.max(1) {
            self.overruns.pop_front();
        }
        self.overruns.push_back(seconds(answered, stop));
        self.record.timing.planner_slack_seconds.push(slack);
        self.record.timing.planning_margin_seconds.push(margin);
        if slack < 0.0 && self.ended.is_none() {
            self.record.event(self.flight_time(), "planner_late", &format!("answer {:.3} s after the action ended", -slack));
        }
    }

    /// `seconds` of mission time as a duration of the wall clock.
    fn since_epoch(&self, seconds: f64) -> Result<std::time::Duration, RuntimeError> {
        // At most a day of mission in a validated scenario, checked for one built in code.
        Ok(crate::seconds::duration("the real-time pacing (runtime.rate, actions.duration, vehicle.hover_time, runtime.planning_margin)", seconds)?)
    }

    /// Driver and observation periods, with the controller at its own rate. In real time
    /// each period ends when the wall clock since the take-off reaches its mission time (a
    /// period that ran late is followed by the next at once, so the two clocks stay together).
    fn run_ticks(&mut self, ticks: usize) -> Result<(), RuntimeError> {
        for _ in 0..ticks {
            if self.ended.is_some() {
                return Ok(());
            }
            while self.next_control <= self.time + 1e-9 {
                let m = &self.last_readings;
                let measured = Measured { forward_velocity: m.forward_velocity, lateral_velocity: m.lateral_velocity, heading: m.heading, altitude: m.altitude };
                let reference = if self.link_hold { holding(self.reference) } else { self.reference };
                let command = self.controller.command(&reference, &measured, self.control_period);
                self.driver.send(&command)?;
                self.next_control += self.control_period;
            }
            if let Some(epoch) = self.epoch {
                let due = epoch + self.since_epoch(self.time + self.dt)?;
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
            }
            let readings = self.driver.tick(self.dt)?;
            self.time += self.dt;
            self.ticks += 1;
            self.observer.update(&readings, self.dt);
            self.last_readings = readings;
            if self.ticks % self.trajectory_every == 0 {
                let (truth, estimate) = (self.truth_pose(), self.estimate_pose());
                self.record.push_trajectory(self.time, truth, estimate);
                self.hook.sample(&mut self.record, || observer::Sample::at(&self.model, self.time, truth, estimate));
            }
            self.ended = match (self.driver.event(), self.started_at.is_some() && readings.target_in_image.is_some()) {
                (Some(VehicleEvent::Collision), _) => Some((Outcome::Collision, self.flight_time())),
                (Some(VehicleEvent::OutOfRegion), _) => Some((Outcome::OutOfRegion, self.flight_time())),
                (Some(VehicleEvent::Preempted), _) => {
                    self.record.event(self.flight_time(), "preempted", "the autopilot left the external-control mode or was disarmed: a pilot has the vehicle");
                    Some((Outcome::Preempted, self.flight_time()))
                }
                (None, true) => Some((Outcome::Detected, self.flight_time())),
                (None, false) => self.failsafe(),
            };
        }
        Ok(())
    }

    /// The failsafe that ends the mission now, if any; a silent link short of landing only
    /// holds position (and starts holding or stops, with an event).
    fn failsafe(&mut self) -> Option<(Outcome, f64)> {
        let now = self.flight_time();
        if self.abort.load(Ordering::Relaxed) {
            self.record.event(now, "aborted", "the operator aborted the mission");
            return Some((Outcome::Aborted, now));
        }
        let position = self.observer.estimate().position;
        if !self.geofence.contains(position) {
            let detail = format!("estimated position ({:.2}, {:.2}, {:.2}) beyond the flying region by more than {} m", position[0], position[1], position[2], self.scenario.failsafe.geofence_margin);
            self.record.event(now, "geofence", &detail);
            return Some((Outcome::Geofence, now));
        }
        let silence = self.driver.link_silence()?;
        let f = &self.scenario.failsafe;
        if silence > f.link_land_after {
            let why = if silence.is_finite() { format!("no heartbeat for {silence:.1} s") } else { "the link closed".to_owned() };
            self.record.event(now, "link_lost", &format!("{why}: landing"));
            return Some((Outcome::LinkLost, now));
        }
        let hold = silence > f.link_hold_after;
        if let Some(hold) = changed(&mut self.link_hold, hold) {
            let (kind, detail) = if hold { ("link_hold", format!("no heartbeat for {silence:.1} s: holding position")) } else { ("link_restored", "heartbeat back: resuming".to_owned()) };
            self.record.event(now, kind, &detail);
        }
        // A silent link stales every reading: while it holds, only the hold is news.
        if !hold && let Some(stale) = changed(&mut self.telemetry_stale, self.driver.telemetry_stale()) {
            let (kind, detail) = if stale { ("telemetry_stale", "the velocity readings stopped: odometry takes the vehicle as still") } else { ("telemetry_restored", "velocity readings back") };
            self.record.event(now, kind, detail);
        }
        None
    }

    fn truth_pose(&self) -> Option<[f64; 4]> {
        self.driver.truth().map(|p| [p.position[0], p.position[1], p.position[2], p.heading])
    }

    fn estimate_pose(&self) -> [f64; 4] {
        let e = self.observer.estimate();
        [e.position[0], e.position[1], e.position[2], e.heading]
    }
}

/// The record of a mission that ended before its flight began (a take-off that failed or was
/// interrupted, the vehicle then told to land): no steps, the `outcome`, an event `kind` with
/// `detail` and the landing, streamed to `observer` as a flown mission is.
pub fn not_flown(scenario: &Scenario, model: &UavModel, solver: &str, seed: u64, observer: Option<&mut dyn MissionObserver>, outcome: Outcome, kind: &str, detail: &str) -> MissionRecord {
    let mut record = MissionRecord::new(scenario, model, solver, seed, Clock::Realtime);
    record.timing.takeoff_unix_ns = unix_now_ns();
    let mut hook = observer::Hook::new(observer, scenario);
    hook.started(&mut record);
    record.event(0.0, kind, detail);
    record.event(0.0, "land", outcome.name());
    record.finish(outcome, 0.0, 0, std::time::Duration::ZERO);
    hook.finished(&mut record);
    record
}

/// `state` set to `now`, and `now` when that changed it.
fn changed(state: &mut bool, now: bool) -> Option<bool> {
    (std::mem::replace(state, now) != now).then_some(now)
}

/// `reference` with the velocities zeroed: hold position at the heading and altitude.
fn holding(reference: Reference) -> Reference {
    Reference { forward_velocity: 0.0, lateral_velocity: 0.0, ..reference }
}

fn unix_now_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

/// The planner's job while an action executes: follow the predicted observation, refine the
/// belief by `place` (see [`belief_at_estimate`]), then plan.
fn follow_and_plan<S, P>(solver: &mut S, action: ActionId, observation: &<S::Model as Pomdp>::Observation, place: P, budget: Option<Budget>, stop: Option<Instant>) -> PlannerResult
where
    S: OnlineSolver,
    S::Model: Pomdp<State = UavState>,
    P: FnOnce(&ParticleBelief<UavState>) -> Option<ParticleBelief<UavState>>,
{
    let update = solver.update(action, observation)?;
    refine_by(solver, place)?;
    Ok((plan_by(solver, budget, stop)?, Some(update)))
}

/// The solver's belief refined by `place`, where it places one.
fn refine_by<S, P>(solver: &mut S, place: P) -> Result<(), SolverError>
where
    S: OnlineSolver,
    S::Model: Pomdp<State = UavState>,
    P: FnOnce(&ParticleBelief<UavState>) -> Option<ParticleBelief<UavState>>,
{
    match place(solver.belief()) {
        Some(placed) => solver.refine_belief(placed),
        None => Ok(()),
    }
}

/// How many model steps a particle of the belief after a camera's fix may take, as the
/// solvers' rejection sampling allows by default.
const FIX_ATTEMPTS_PER_PARTICLE: usize = 100;

/// [`follow_and_plan`] after a camera's fix: `filter` gives the belief after it from the
/// solver's, as many particles as before within as many model steps per particle as
/// [`FIX_ATTEMPTS_PER_PARTICLE`]; placed by `place`, it becomes the solver's (its tree starts
/// afresh), then it plans.
fn follow_fix_and_plan<S, F, P>(solver: &mut S, filter: F, place: P, budget: Option<Budget>, stop: Option<Instant>) -> PlannerResult
where
    S: OnlineSolver,
    S::Model: Pomdp<State = UavState>,
    F: FnOnce(&ParticleBelief<UavState>, usize, usize) -> Result<(ParticleBelief<UavState>, UpdateStats), ModelError>,
    P: FnOnce(&ParticleBelief<UavState>) -> Option<ParticleBelief<UavState>>,
{
    let n = solver.belief().len().max(1);
    let (belief, stats) = filter(solver.belief(), n, n * FIX_ATTEMPTS_PER_PARTICLE)?;
    solver.reset(place(&belief).unwrap_or(belief))?;
    let update = UpdateReport { rejection: stats.accepted, particles: stats.accepted, ..UpdateReport::default() };
    Ok((plan_by(solver, budget, stop)?, Some(update)))
}

/// The shortest search a real-time plan gets when its deadline is (nearly) gone: the best
/// action of what the tree holds, answered at once.
const LEAST_SEARCH: std::time::Duration = std::time::Duration::from_millis(1);

/// Plans with `budget`, its time cut to what is left until `stop` (real time).
fn plan_by<S: OnlineSolver>(solver: &mut S, budget: Option<Budget>, stop: Option<Instant>) -> Result<Plan, SolverError> {
    if let (Some(budget), Some(stop)) = (budget, stop) {
        let left = stop.saturating_duration_since(Instant::now()).max(LEAST_SEARCH);
        solver.set_budget(Budget { time: Some(budget.time.map_or(left, |t| t.min(left))), ..budget })?;
    }
    solver.plan()
}

/// A fresh belief around the estimate, keeping the target particles of the old one.
fn restart_belief<S>(model: &UavModel, solver: &mut S, estimate: &Estimate, rng: &mut rng::Rng) -> Result<(), SolverError>
where
    S: OnlineSolver,
    S::Model: Pomdp<State = UavState>,
{
    let targets: Vec<Vec3> = solver.belief().particles().iter().map(|s| s.target).collect();
    let state = UavState { position: estimate.position, heading: estimate.heading, forward_velocity: estimate.forward_velocity, lateral_velocity: estimate.lateral_velocity, target: [0.0; 3], odometry: Default::default() };
    let n = solver.belief().len().max(1);
    let belief: ParticleBelief<UavState> = model.belief_around(&state, &targets, n, rng)?;
    solver.reset(belief)
}

/// Moves the belief by `drift`, the horizontal way the dead reckoning went during the hover
/// (from the place, so with the drift of the autopilot's take-off before it).
/// The initial belief puts the dead-reckoned position at `uav.start`, and every observation
/// is the cell of the estimate's prediction: a vehicle whose hover moved its estimate (a real
/// autopilot's velocity hold drifts by centimetres) would observe cells its particles cannot
/// reach after the first action when the two straddle a cell boundary, and the belief would
/// empty. The first plan's tree, grown from the old particles, is dropped; its action is kept
/// (the next update rebuilds the belief from the moved particles).
fn follow_hover_drift<S>(solver: &mut S, drift: [f64; 2]) -> Result<(), SolverError>
where
    S: OnlineSolver,
    S::Model: Pomdp<State = UavState>,
{
    if drift == [0.0; 2] {
        return Ok(());
    }
    let belief = moved_by(solver.belief(), drift);
    solver.reset(belief)
}

/// After a hold (no action flown for an action's time: a silent link, a change of the
/// environment, a restarted belief; the vehicle may have held from inside the action before),
/// the belief the hold kept follows the vehicle to where the estimate is at its end, `to`
/// (placed by it, [`belief_at_estimate`]; under the paper's model moved as the estimate moved
/// from `from`), at `to`'s velocities: the vehicle has stopped. The search is kept (ABT's
/// revision of a change lives in it); the next action's observation is then met by particles
/// that fly from where the vehicle holds, as it does.
fn follow_hold<S>(model: &UavModel, solver: &mut S, from: &Estimate, to: &Estimate) -> Result<(), SolverError>
where
    S: OnlineSolver,
    S::Model: Pomdp<State = UavState>,
{
    let belief = belief_at_estimate(model, solver.belief(), [to.position[0], to.position[1]], None)
        .unwrap_or_else(|| moved_by(solver.belief(), [to.position[0] - from.position[0], to.position[1] - from.position[1]]));
    solver.refine_belief(at_velocities(&belief, to.forward_velocity, to.lateral_velocity))
}

/// `belief` moved horizontally by `by`.
fn moved_by(belief: &ParticleBelief<UavState>, by: [f64; 2]) -> ParticleBelief<UavState> {
    let moved = |s: &UavState| UavState { position: [s.position[0] + by[0], s.position[1] + by[1], s.position[2]], ..*s };
    ParticleBelief::new(belief.particles().iter().map(moved).collect())
}

/// `belief` with every particle at the forward and lateral velocities given.
fn at_velocities(belief: &ParticleBelief<UavState>, forward_velocity: f64, lateral_velocity: f64) -> ParticleBelief<UavState> {
    let set = |s: &UavState| UavState { forward_velocity, lateral_velocity, ..*s };
    ParticleBelief::new(belief.particles().iter().map(set).collect())
}

#[cfg(test)]
mod tests;
