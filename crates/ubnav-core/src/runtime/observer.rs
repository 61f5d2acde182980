//! The mission observer hook: what a live view or a flight log sees while the mission flies.
//!
//! The runtime calls a [`MissionObserver`] at take-off, at every 10 Hz trajectory sample, when
//! each action starts and ends, for every recorded event, and at the end, so a log written from
//! these calls survives a crash or a cut link. Every time handed to the observer is mission time:
//! seconds since take-off (the record counts step and event times from the end of the hover,
//! [`MissionRecord::flight_start`]).
//!
//! A failing observer never stops the flight: its error is recorded as an `observer_error`
//! event and the observer is not called again. Without an observer each call is one branch.

use serde::Serialize;

use super::{BeliefRecord, EventRecord, MissionRecord, StepRecord};
use crate::solvers::PlanStats;
use crate::models::uav::{UavModel, UavState};
use crate::pomdp::ActionId;
use crate::scenario::{Change, Scenario, apply_change};

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ObserverError(pub String);

#[derive(Debug, Clone, Serialize)]
pub struct MissionStart<'a> {
    pub scenario: &'a str,
    pub solver: &'a str,
    pub seed: u64,
    pub clock: &'static str,
    /// Wall-clock time of the take-off (ns since the Unix epoch).
    pub takeoff_unix_ns: u64,
    pub action_names: &'a [String],
}

/// One 10 Hz trajectory sample; poses are x, y, z, heading (rad).
#[derive(Debug, Clone, Serialize)]
pub struct Sample {
    pub time: f64,
    pub true_pose: Option<[f64; 4]>,
    pub estimated_pose: [f64; 4],
    /// The downward camera's footprint on the floor (front-left corner first, counter-clockwise
    /// seen from above), at the true pose when it is known, else at the estimate.
    pub footprint: [[f64; 2]; 4],
}

impl Sample {
    pub(crate) fn at(model: &UavModel, time: f64, true_pose: Option<[f64; 4]>, estimated_pose: [f64; 4]) -> Self {
        let [x, y, z, heading] = true_pose.unwrap_or(estimated_pose);
        let state = UavState { position: [x, y, z], heading, forward_velocity: 0.0, lateral_velocity: 0.0, target: [0.0; 3], odometry: Default::default() };
        Self { time, true_pose, estimated_pose, footprint: model.footprint(&state).corners() }
    }
}

/// What is known when an action starts: the action, the plan that chose it and the belief.
#[derive(Debug, Clone, Serialize)]
pub struct StepStarted<'a> {
    pub time: f64,
    pub index: usize,
    pub action: Option<ActionId>,
    pub action_name: &'a str,
    pub predicted_pose: Option<[f64; 4]>,
    pub planner: Option<&'a PlanStats>,
    pub belief: &'a BeliefRecord,
}

#[derive(Debug, Clone, Serialize)]
pub struct StepEnded<'a> {
    pub time: f64,
    pub step: &'a StepRecord,
}

#[derive(Debug, Clone, Serialize)]
pub struct EventAt<'a> {
    pub time: f64,
    pub event: &'a EventRecord,
}

/// The world after an environment change: the scenario with every change so far applied.
#[derive(Debug, Clone, Serialize)]
pub struct WorldChanged<'a> {
    pub time: f64,
    pub world: &'a Scenario,
}

/// Receives a mission as it flies; every method defaults to doing nothing.
pub trait MissionObserver {
    fn started(&mut self, _start: &MissionStart<'_>) -> Result<(), ObserverError> {
        Ok(())
    }
    fn sample(&mut self, _sample: &Sample) -> Result<(), ObserverError> {
        Ok(())
    }
    fn step_started(&mut self, _step: &StepStarted<'_>) -> Result<(), ObserverError> {
        Ok(())
    }
    fn step_ended(&mut self, _step: &StepEnded<'_>) -> Result<(), ObserverError> {
        Ok(())
    }
    fn event(&mut self, _event: &EventAt<'_>) -> Result<(), ObserverError> {
        Ok(())
    }
    fn world_changed(&mut self, _world: &WorldChanged<'_>) -> Result<(), ObserverError> {
        Ok(())
    }
    /// The complete record, as `mission.json` will hold it.
    fn finished(&mut self, _record: &MissionRecord) -> Result<(), ObserverError> {
        Ok(())
    }
}

/// The mission's optional observer. Events are forwarded from the record before every other
/// call, so the runtime records them in one place whoever raised them.
pub(crate) struct Hook<'a> {
    observer: Option<&'a mut dyn MissionObserver>,
    events_sent: usize,
    /// The world as the scheduled changes left it, kept only for an observer.
    world: Option<Scenario>,
}

impl<'a> Hook<'a> {
    pub(crate) fn new(observer: Option<&'a mut dyn MissionObserver>, scenario: &Scenario) -> Self {
        let world = observer.as_ref().map(|_| scenario.clone());
        Self { observer, events_sent: 0, world }
    }

    pub(crate) fn started(&mut self, record: &mut MissionRecord) {
        let start = MissionStart {
            scenario: &record.scenario,
            solver: &record.solver,
            seed: record.seed,
            clock: record.clock,
            takeoff_unix_ns: record.timing.takeoff_unix_ns,
            action_names: &record.action_names,
        };
        let result = self.observer.as_deref_mut().map(|o| o.started(&start));
        self.settle(record, result);
    }

    pub(crate) fn sample(&mut self, record: &mut MissionRecord, sample: impl FnOnce() -> Sample) {
        self.forward_events(record);
        let result = self.observer.as_deref_mut().map(|o| o.sample(&sample()));
        self.settle(record, result);
    }

    pub(crate) fn step_started(&mut self, record: &mut MissionRecord, step: &super::StepStart) {
        self.forward_events(record);
        let Some(o) = self.observer.as_deref_mut() else { return };
        let planner = step.plan.as_ref().map(|p| &p.stats);
        let action_name = record.action_name(step.action);
        let started = StepStarted {
            time: record.flight_start + step.time,
            index: step.index,
            action: step.action,
            action_name: &action_name,
            predicted_pose: step.predicted.as_ref().map(super::record::pose),
            planner,
            belief: &step.belief,
        };
        let result = o.step_started(&started);
        self.settle(record, Some(result));
    }

    pub(crate) fn step_ended(&mut self, record: &mut MissionRecord) {
        self.forward_events(record);
        let result = match (self.observer.as_deref_mut(), record.records.last()) {
            (Some(o), Some(step)) => Some(o.step_ended(&StepEnded { time: record.flight_start + step.time, step })),
            _ => None,
        };
        self.settle(record, result);
    }

    /// After `change` happened at flight time `time`.
    pub(crate) fn world_changed(&mut self, record: &mut MissionRecord, time: f64, change: &Change) {
        self.forward_events(record);
        let (Some(o), Some(world)) = (self.observer.as_deref_mut(), self.world.as_mut()) else { return };
        // The changes were checked at load time in this order, so each one applies.
        if apply_change(world, change).is_ok() {
            let result = o.world_changed(&WorldChanged { time: record.flight_start + time, world });
            self.settle(record, Some(result));
        }
    }

    pub(crate) fn finished(&mut self, record: &mut MissionRecord) {
        self.forward_events(record);
        let result = self.observer.as_deref_mut().map(|o| o.finished(record));
        self.settle(record, result);
    }

    fn forward_events(&mut self, record: &mut MissionRecord) {
        while let Some(o) = self.observer.as_deref_mut()
            && let Some(event) = record.events.get(self.events_sent)
        {
            self.events_sent += 1;
            let result = o.event(&EventAt { time: record.flight_start + event.time, event });
            self.settle(record, Some(result));
        }
    }

    /// A failed call detaches the observer and leaves an event in the record.
    fn settle(&mut self, record: &mut MissionRecord, result: Option<Result<(), ObserverError>>) {
        if let Some(Err(e)) = result {
            self.observer = None;
            let time = record.trajectory.time.last().map_or(0.0, |t| (t - record.flight_start).max(0.0));
            record.event(time, "observer_error", &format!("the mission observer failed and was detached: {e}"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::{Clock, Outcome, SimulationOptions, simulate, simulate_observed};
    use crate::scenario::{ScheduledChange, builtin};
    use crate::solvers::{Budget, SolverKind};

    /// Keeps what it is told, in order; fails on the `fail_at`-th sample.
    #[derive(Default)]
    struct Recorder {
        calls: Vec<&'static str>,
        samples: Vec<Sample>,
        started: Vec<(f64, usize, usize)>,
        ended: Vec<(f64, StepRecord)>,
        events: Vec<(f64, String)>,
        worlds: Vec<(f64, usize)>,
        fail_at: Option<usize>,
    }

    impl MissionObserver for Recorder {
        fn started(&mut self, start: &MissionStart<'_>) -> Result<(), ObserverError> {
            assert_eq!(start.clock, "lockstep");
            self.calls.push("started");
            Ok(())
        }
        fn sample(&mut self, sample: &Sample) -> Result<(), ObserverError> {
            if self.fail_at == Some(self.samples.len()) {
                return Err(ObserverError("disk full".into()));
            }
            self.calls.push("sample");
            self.samples.push(sample.clone());
            Ok(())
        }
        fn step_started(&mut self, step: &StepStarted<'_>) -> Result<(), ObserverError> {
            self.calls.push("step_started");
            self.started.push((step.time, step.index, step.belief.particles));
            Ok(())
        }
        fn step_ended(&mut self, step: &StepEnded<'_>) -> Result<(), ObserverError> {
            self.calls.push("step_ended");
            self.ended.push((step.time, step.step.clone()));
            Ok(())
        }
        fn event(&mut self, event: &EventAt<'_>) -> Result<(), ObserverError> {
            self.events.push((event.time, event.event.kind.clone()));
            Ok(())
        }
        fn world_changed(&mut self, world: &WorldChanged<'_>) -> Result<(), ObserverError> {
            self.worlds.push((world.time, world.world.obstacles.len()));
            Ok(())
        }
        fn finished(&mut self, _record: &MissionRecord) -> Result<(), ObserverError> {
            self.calls.push("finished");
            Ok(())
        }
    }

    const TARGET: [f64; 3] = [5.0, 1.0, 0.15];

    /// The five-obstacle scenario, one obstacle removed after 1 s of flight.
    fn setup() -> (Scenario, SimulationOptions) {
        let mut sc = Scenario::from_toml(builtin("paper-five-obstacles").unwrap(), "five").unwrap();
        sc.changes.push(ScheduledChange { time: 1.0, change: Change::RemoveObstacle { name: "A-low".into() } });
        (sc, SimulationOptions { solver: SolverKind::Pomcp, budget: Some(Budget::simulations(300)), threads: 1, seed: 3, clock: Clock::Lockstep })
    }

    fn fly(recorder: &mut Recorder) -> MissionRecord {
        let (sc, options) = setup();
        simulate_observed(&sc, TARGET, &options, Some(recorder), std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false))).unwrap()
    }

    #[test]
    fn the_observer_sees_what_the_record_keeps_while_it_is_made() {
        let mut seen = Recorder::default();
        let r = fly(&mut seen);
        assert_eq!(r.outcome, Outcome::Detected);
        assert_eq!(seen.calls.first(), Some(&"started"));
        assert_eq!(seen.calls.last(), Some(&"finished"));
        let times: Vec<f64> = seen.samples.iter().map(|s| s.time).collect();
        assert_eq!(times, r.trajectory.time);
        assert!(seen.samples.iter().zip(&r.trajectory.true_pose).all(|(s, p)| s.true_pose == Some(*p)));
        // Steps in mission time, after the hover; each start before its end.
        assert!(r.flight_start > 0.0);
        let ended: Vec<&StepRecord> = seen.ended.iter().map(|(_, s)| s).collect();
        assert_eq!(ended, r.records.iter().collect::<Vec<_>>());
        for ((t0, k, particles), (t1, step)) in seen.started.iter().zip(&seen.ended) {
            assert_eq!((*k, *particles), (step.index, step.belief.particles));
            assert!((t0 - (r.flight_start + step.time)).abs() < 1e-12 && t0 == t1);
        }
        let order: Vec<&str> = seen.calls.iter().copied().filter(|c| c.starts_with("step")).collect();
        assert!(order.chunks(2).all(|c| c == ["step_started", "step_ended"]));
        // The footprint lies around the pose on the floor.
        let s = &seen.samples[seen.samples.len() / 2];
        let [x, y, ..] = s.true_pose.unwrap();
        assert!(s.footprint.iter().all(|c| (c[0] - x).hypot(c[1] - y) < 2.0));
        let kinds: Vec<&str> = seen.events.iter().map(|(_, k)| k.as_str()).collect();
        assert_eq!(kinds, ["environment_change"]);
        assert_eq!(seen.worlds, [(r.flight_start + r.events[0].time, 4)]);
        assert_eq!(seen.events[0].0, seen.worlds[0].0);
    }

    #[test]
    fn a_failing_observer_is_detached_and_recorded_without_changing_the_flight() {
        let mut failing = Recorder { fail_at: Some(5), ..Recorder::default() };
        let r = fly(&mut failing);
        assert_eq!(failing.samples.len(), 5);
        assert!(!failing.calls.contains(&"finished"));
        let errors: Vec<&EventRecord> = r.events.iter().filter(|e| e.kind == "observer_error").collect();
        assert_eq!(errors.len(), 1);
        assert!(errors[0].detail.contains("disk full"), "{}", errors[0].detail);
        let (sc, options) = setup();
        let alone = simulate(&sc, TARGET, &options).unwrap();
        assert_eq!(alone.trajectory, r.trajectory);
        assert_eq!(alone.records, r.records);
    }
}
