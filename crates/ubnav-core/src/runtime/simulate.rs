//! One simulated mission from a scenario: the built-in vehicle, the scenario's planner
//! settings and the chosen solver, wired together.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use super::{Clock, Mission, MissionObserver, MissionRecord, RuntimeError};
use crate::geometry::Vec3;
use crate::models::uav::UavModel;
use crate::scenario::{OnChange, Rollout, Scenario};
use crate::solvers::search::derive_seed;
use crate::solvers::{AnySolver, Budget, ChangeHandling, Reinvigoration, RolloutPolicy, SolverKind, SolverSettings};
use crate::vehicle::VehicleDriver;
use crate::vehicle::camera::{Camera, WithCamera};
use crate::vehicle::sim::SimVehicle;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulationOptions {
    pub solver: SolverKind,
    /// Per plan; `None` for the scenario's `planner.planning_time`.
    pub budget: Option<Budget>,
    pub threads: usize,
    pub seed: u64,
    pub clock: Clock,
}

/// The solver settings of the scenario's `[planner]` section.
pub fn planner_settings(scenario: &Scenario, budget: Budget, threads: usize, seed: u64) -> SolverSettings {
    let p = &scenario.planner;
    SolverSettings {
        rollout: match p.rollout {
            Rollout::Uniform => RolloutPolicy::Uniform,
            Rollout::Preferred => RolloutPolicy::Preferred,
        },
        use_heuristic: Some(p.heuristic),
        reinvigoration: Some(Reinvigoration { min_particles: p.particles, ..Reinvigoration::default() }),
        on_change: Some(match p.on_change {
            OnChange::Revise => ChangeHandling::Revise,
            OnChange::Reset => ChangeHandling::Reset,
            OnChange::Auto => ChangeHandling::Auto,
        }),
        max_depth: p.max_depth,
        ..SolverSettings::new(budget, threads, seed, p.particles)
    }
}

/// Flies the scenario in simulation with the true target at `target` (the target prior is
/// centred there too, with the scenario's spread).
pub fn simulate(scenario: &Scenario, target: Vec3, options: &SimulationOptions) -> Result<MissionRecord, RuntimeError> {
    simulate_observed(scenario, target, options, None, Arc::new(AtomicBool::new(false)))
}

/// [`simulate`], streaming the mission to `observer` while it flies; setting `abort` ends it
/// as `aborted`, with its record.
pub fn simulate_observed(scenario: &Scenario, target: Vec3, options: &SimulationOptions, observer: Option<&mut dyn MissionObserver>, abort: Arc<AtomicBool>) -> Result<MissionRecord, RuntimeError> {
    simulate_seen(scenario, target, options, None, observer, abort)
}

/// [`simulate_observed`], the tag fixes and target detections read by `camera` (at `rate` Hz)
/// instead of the simulator's synthetic ones when it is given.
pub fn simulate_seen(scenario: &Scenario, target: Vec3, options: &SimulationOptions, camera: Option<(&mut dyn Camera, f64)>, observer: Option<&mut dyn MissionObserver>, abort: Arc<AtomicBool>) -> Result<MissionRecord, RuntimeError> {
    // The world collides with the true radius; the planner keeps its safety margin.
    let world = Arc::new(UavModel::with_target(scenario, target)?);
    let model = Arc::new(UavModel::for_planning(scenario, target)?);
    let heading = scenario.uav.heading_deg.to_radians();
    let mut vehicle = SimVehicle::new(scenario, world, scenario.uav.start, heading, target, derive_seed(options.seed, 10));
    match camera {
        Some((camera, rate)) => fly(scenario, model, &mut WithCamera::new(&mut vehicle, camera, rate), options, Some(target), observer, abort),
        None => fly(scenario, model, &mut vehicle, options, Some(target), observer, abort),
    }
}

/// Flies the scenario with `driver` and the chosen solver planning on `model`, streaming it to
/// `observer`; `true_target` is recorded when known, `abort` lands and ends the mission when set.
pub fn fly<D: VehicleDriver>(scenario: &Scenario, model: Arc<UavModel>, driver: &mut D, options: &SimulationOptions, true_target: Option<Vec3>, observer: Option<&mut dyn MissionObserver>, abort: Arc<AtomicBool>) -> Result<MissionRecord, RuntimeError> {
    let budget = match options.budget {
        Some(b) => b,
        None => Budget::time(crate::seconds::duration("planner.planning_time", scenario.planner.planning_time)?),
    };
    let mission = Mission::new(scenario, model.clone(), driver, options.clock, options.seed, options.solver.name(), true_target).with_abort(abort).with_budget(budget);
    // The mission borrows the observer for less long than the caller lends it.
    let mission = mission.with_observer(observer.map(|o| o as &mut dyn MissionObserver));
    let settings = planner_settings(scenario, budget, options.threads, derive_seed(options.seed, 11));
    Ok(mission.fly(&mut AnySolver::new(options.solver, model, &settings)?))
}
