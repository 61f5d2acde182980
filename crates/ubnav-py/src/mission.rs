//! Missions from Python: one simulated flight, returned as its JSON record.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use pyo3::prelude::*;
use ubnav_core::runtime::{self, Clock, MissionObserver, RuntimeError, SimulationOptions};
use ubnav_core::solvers::SolverKind;

use ubnav_core::vehicle::camera::Camera;

use crate::args::{fit, opt_int};
use crate::camera::PyCamera;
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
/// (see `observer.rs`). Ctrl-C ends the mission as `aborted` and still returns its record.
/// `camera` (see `camera.rs`) reads the tags and the target instead of the synthetic sensors.
/// Returns the mission record as JSON text.
#[pyfunction]
#[pyo3(signature = (scenario, target, *, solver = "pomcp", seed = 0, planning_time = None, simulations = None, threads = 1, realtime = false, observer = None, camera = None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_mission(py: Python<'_>, scenario: &PyScenario, target: &Bound<'_, PyAny>, solver: &str, seed: i128, planning_time: Option<f64>, simulations: Option<&Bound<'_, PyAny>>, threads: i128, realtime: bool, observer: Option<Py<PyAny>>, camera: Option<Py<PyAny>>) -> PyResult<String> {
    let (seed, simulations, threads): (u64, Option<u64>, usize) = (fit("seed", seed)?, opt_int("simulations", simulations)?, fit("threads", threads)?);
    let target = crate::args::point("target", target)?;
    let solver = SolverKind::parse(solver).map_err(pyo3::exceptions::PyValueError::new_err)?;
    let budget = if planning_time.is_none() && simulations.is_none() { None } else { Some(budget_from(planning_time, simulations)?) };
    if let Some(problem) = ubnav_core::solvers::search::threads_problem(threads) {
        return Err(pyo3::exceptions::PyValueError::new_err(problem));
    }
    let options = SimulationOptions { solver, budget, threads, seed, clock: if realtime { Clock::Realtime } else { Clock::Lockstep } };
    let sc = &scenario.inner;
    let abort = Arc::new(AtomicBool::new(false));
    let mut observer = observer.map(|o| PyObserver::new(o, abort.clone()));
    let mut camera = camera.map(|c| PyCamera::new(py, c, abort.clone())).transpose()?;
    let flag = abort.clone();
    let flown = interruptible(py, &abort, || {
        let camera = camera.as_mut().map(|(c, rate)| (c as &mut dyn Camera, *rate));
        runtime::simulate_seen(sc, crate::uav::vec3(target), &options, camera, observer.as_mut().map(|o| o as &mut dyn MissionObserver), flag)
    })?;
    let interrupt = observer.and_then(PyObserver::into_interrupt);
    match (flown, interrupt) {
        (Ok(record), _) => Ok(record.to_json()),
        (Err(_), Some(interrupt)) => Err(interrupt),
        (Err(e), None) => Err(runtime_error(e)),
    }
}

/// How often the waiting Python thread looks for Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Runs `flight` in its own thread while this one takes Ctrl-C: a signal sets `abort` (the
/// mission lands and returns its record, which a flight's user must not lose). Only Python's
/// main thread receives signals: elsewhere (an evaluation's worker) the flight just runs, and
/// the main thread's KeyboardInterrupt stops what has not started.
pub fn interruptible<T: Send>(py: Python<'_>, abort: &AtomicBool, flight: impl FnOnce() -> T + Send) -> PyResult<T> {
    let threading = py.import("threading")?;
    if !threading.call_method0("current_thread")?.is(&threading.call_method0("main_thread")?) {
        return Ok(py.detach(flight));
    }
    std::thread::scope(|scope| {
        let handle = scope.spawn(flight);
        while !handle.is_finished() {
            if py.check_signals().is_err() {
                abort.store(true, Ordering::Relaxed);
            }
            py.detach(|| std::thread::sleep(SIGNAL_POLL));
        }
        handle.join().map_err(|_| crate::errors::VehicleError::new_err("the flight thread panicked; a real vehicle's own failsafe takes over as setpoints stop"))
    })
}

/// The JSON Schema of the mission records `simulate_mission` and `fly_vehicle` return, as JSON
/// text: generated from the core's record types, so that Python checks records against them.
///
/// >>> import json
/// >>> from ubnav import _core
/// >>> schema = json.loads(_core.mission_record_schema())
/// >>> "outcome" in schema["required"] and "StepRecord" in schema["$defs"]
/// True
#[pyfunction]
pub fn mission_record_schema() -> String {
    runtime::mission_record_schema().to_string()
}
