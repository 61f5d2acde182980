//! Missions from Python: one simulated flight, returned as its JSON record.

use pyo3::prelude::*;
use ubnav_core::runtime::{self, Clock, MissionObserver, RuntimeError, SimulationOptions};
use ubnav_core::solvers::SolverKind;

use crate::args::{fit, opt_int};
use crate::errors::{model_error, scenario_error};
use crate::observer::PyObserver;
use crate::scenario::PyScenario;
use crate::solver::{budget_from, solver_error};

pub fn runtime_error(e: RuntimeError) -> PyErr {
    match e {
        RuntimeError::Solver(s) => solver_error(s),
        RuntimeError::Scenario(s) => scenario_error(s),
        RuntimeError::Seconds(s) => pyo3::exceptions::PyValueError::new_err(s.to_string()),
        RuntimeError::Driver(d) => model_error(ubnav_core::ModelError::Callback { callback: "vehicle driver", message: d.to_string() }),
    }
}

/// Flies `scenario` in simulation with the true target at `target` (x, y, z), the target prior
/// centred there. Budget per plan: `planning_time` (s) and/or `simulations`, default the
/// scenario's planning time. `observer(kind, payload_json)` sees the mission while it flies
/// (see `observer.rs`). Returns the mission record as JSON text.
#[pyfunction]
#[pyo3(signature = (scenario, target, *, solver = "pomcp", seed = 0, planning_time = None, simulations = None, threads = 1, realtime = false, observer = None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_mission(py: Python<'_>, scenario: &PyScenario, target: &Bound<'_, PyAny>, solver: &str, seed: i128, planning_time: Option<f64>, simulations: Option<&Bound<'_, PyAny>>, threads: i128, realtime: bool, observer: Option<Py<PyAny>>) -> PyResult<String> {
    let (seed, simulations, threads): (u64, Option<u64>, usize) = (fit("seed", seed)?, opt_int("simulations", simulations)?, fit("threads", threads)?);
    let target = crate::args::point("target", target)?;
    let solver = SolverKind::parse(solver).map_err(pyo3::exceptions::PyValueError::new_err)?;
    let budget = if planning_time.is_none() && simulations.is_none() { None } else { Some(budget_from(planning_time, simulations)?) };
    if let Some(problem) = ubnav_core::solvers::search::threads_problem(threads) {
        return Err(pyo3::exceptions::PyValueError::new_err(problem));
    }
    let options = SimulationOptions { solver, budget, threads, seed, clock: if realtime { Clock::Realtime } else { Clock::Lockstep } };
    let sc = &scenario.inner;
    let mut observer = observer.map(PyObserver::new);
    let flown = py.detach(|| runtime::simulate_observed(sc, crate::uav::vec3(target), &options, observer.as_mut().map(|o| o as &mut dyn MissionObserver)));
    if let Some(interrupt) = observer.and_then(PyObserver::into_interrupt) {
        return Err(interrupt);
    }
    Ok(flown.map_err(runtime_error)?.to_json())
}

/// The JSON Schema of the mission records `simulate_mission` and `fly_vehicle` return, as JSON
/// text: generated from the core's record types, so that Python checks records against them.
#[pyfunction]
pub fn mission_record_schema() -> String {
    runtime::mission_record_schema().to_string()
}
