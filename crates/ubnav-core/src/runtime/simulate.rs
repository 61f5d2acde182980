//! One simulated mission from a scenario: the built-in vehicle, the scenario's planner
//! settings and the chosen solver, wired together.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use super::{Clock, Mission, MissionObserver, MissionRecord, RuntimeError};
use crate::geometry::Vec3;
use crate::models::uav::UavModel;
use crate::scenario::{OnChange, Rollout, Scenario};
use crate::solvers::search::derive_seed;
use crate::solvers::{Abt, AbtConfig, Budget, ChangeHandling, Pomcp, PomcpConfig, Reinvigoration, RolloutPolicy};
use crate::vehicle::VehicleDriver;
use crate::vehicle::sim::SimVehicle;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverKind {
    Pomcp,
    Abt,
}

impl SolverKind {
    pub fn parse(name: &str) -> Result<Self, String> {
        match name {
            "pomcp" => Ok(SolverKind::Pomcp),
            "abt" => Ok(SolverKind::Abt),
            other => Err(format!("unknown solver `{other}`; available: pomcp, abt")),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SolverKind::Pomcp => "pomcp",
            SolverKind::Abt => "abt",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulationOptions {
    pub solver: SolverKind,
    /// Per plan; `None` for the scenario's `planner.planning_time`.
    pub budget: Option<Budget>,
    pub threads: usize,
    pub seed: u64,
    pub clock: Clock,
}

fn rollout_policy(scenario: &Scenario) -> RolloutPolicy {
    match scenario.planner.rollout {
        Rollout::Uniform => RolloutPolicy::Uniform,
        Rollout::Preferred => RolloutPolicy::Preferred,
    }
}

fn reinvigoration(scenario: &Scenario) -> Reinvigoration {
    Reinvigoration { min_particles: scenario.planner.particles, ..Reinvigoration::default() }
}

/// POMCP configured by the scenario's `[planner]` section.
pub fn pomcp_config(scenario: &Scenario, budget: Budget, threads: usize, seed: u64) -> PomcpConfig {
    let p = &scenario.planner;
    PomcpConfig {
        budget,
        threads,
        seed,
        rollout: rollout_policy(scenario),
        use_heuristic: p.heuristic,
        initial_particles: p.particles,
        reinvigoration: reinvigoration(scenario),
        ..PomcpConfig::default()
    }
}

/// ABT configured by the scenario's `[planner]` section.
pub fn abt_config(scenario: &Scenario, budget: Budget, threads: usize, seed: u64) -> AbtConfig {
    let p = &scenario.planner;
    AbtConfig {
        budget,
        threads,
        seed,
        rollout: rollout_policy(scenario),
        use_heuristic: p.heuristic,
        initial_particles: p.particles,
        reinvigoration: reinvigoration(scenario),
        changes: match p.on_change {
            OnChange::Revise => ChangeHandling::Revise,
            OnChange::Reset => ChangeHandling::Reset,
            OnChange::Auto => ChangeHandling::Auto,
        },
        ..AbtConfig::default()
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
    // The world collides with the true radius; the planner keeps its safety margin.
    let world = Arc::new(UavModel::with_target(scenario, target)?);
    let model = Arc::new(UavModel::for_planning(scenario, target)?);
    let heading = scenario.uav.heading_deg.to_radians();
    let mut vehicle = SimVehicle::new(scenario, world, scenario.uav.start, heading, target, derive_seed(options.seed, 10));
    fly(scenario, model, &mut vehicle, options, Some(target), observer, abort)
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
    match options.solver {
        SolverKind::Pomcp => {
            let mut solver = Pomcp::new(model, pomcp_config(scenario, budget, options.threads, derive_seed(options.seed, 11)))?;
            mission.fly(&mut solver)
        }
        SolverKind::Abt => {
            let mut solver = Abt::new(model, abt_config(scenario, budget, options.threads, derive_seed(options.seed, 11)))?;
            mission.fly(&mut solver)
        }
    }
}
