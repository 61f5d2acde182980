//! Vehicles from Python: the built-in simulator, stepped by hand (the fake PX4 of the tests
//! flies it behind a MAVLink interface), and flights of a real vehicle over MAVLink.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use ubnav_core::models::uav::UavModel;
use ubnav_core::runtime::{Clock, MissionObserver, SimulationOptions};
use ubnav_core::solvers::SolverKind;
use ubnav_core::vehicle::sim::SimVehicle;
use ubnav_core::vehicle::{Command, ControlOutput, VehicleDriver, VehicleEvent};
use ubnav_mavlink::FlightError;

use ubnav_core::vehicle::camera::Camera;

use crate::args::{fit, opt_int, point};
use crate::camera::PyCamera;
use crate::errors::{VehicleError, scenario_error};
use crate::mission::{interruptible, runtime_error};
use crate::observer::PyObserver;
use crate::scenario::PyScenario;
use crate::solver::budget_from;
use crate::uav::vec3;

/// The built-in multirotor simulator: rate and climb commands in, sensors and true pose out.
#[pyclass(name = "SimVehicle", module = "ubnav._core")]
pub struct PySimVehicle {
    inner: SimVehicle,
}

#[pymethods]
impl PySimVehicle {
    /// A vehicle at rest at `start` with `heading` (rad), the true target at `target`; `seed`
    /// drives the disturbances and sensor noise.
    #[new]
    fn new(scenario: &PyScenario, start: &Bound<'_, PyAny>, heading: f64, target: &Bound<'_, PyAny>, seed: i128) -> PyResult<Self> {
        let (start, target) = (point("start", start)?, point("target", target)?);
        let world = Arc::new(UavModel::with_target(&scenario.inner, vec3(target)).map_err(scenario_error)?);
        let inner = SimVehicle::new(&scenario.inner, world, vec3(start), heading, vec3(target), fit("seed", seed)?);
        if let Some(problem) = inner.start_problem() {
            return Err(pyo3::exceptions::PyValueError::new_err(problem));
        }
        Ok(Self { inner })
    }

    /// Holds these commands (rad/s, m/s; the simulator's sign conventions) until the next.
    fn send(&mut self, pitch_rate: f64, roll_rate: f64, yaw_rate: f64, climb_rate: f64) -> PyResult<()> {
        let output = ControlOutput { pitch_rate, roll_rate, yaw_rate, climb_rate };
        self.inner.send(&Command { output, ..Default::default() }).map_err(|e| VehicleError::new_err(e.to_string()))
    }

    /// Integrates `dt` seconds; returns the sensor readings as a dict.
    fn tick<'py>(&mut self, py: Python<'py>, dt: f64) -> PyResult<Bound<'py, PyDict>> {
        let r = self.inner.tick(dt).map_err(|e| VehicleError::new_err(e.to_string()))?;
        let d = PyDict::new(py);
        d.set_item("forward_velocity", r.forward_velocity)?;
        d.set_item("lateral_velocity", r.lateral_velocity)?;
        d.set_item("heading", r.heading)?;
        d.set_item("altitude", r.altitude)?;
        d.set_item("tag_fix", r.tag_fix.map(|f| (f.tag, (f.position[0], f.position[1], f.position[2]))))?;
        d.set_item("position_fix", r.position_fix.map(|f| ((f.position[0], f.position[1]), f.sd)))?;
        d.set_item("target_in_image", r.target_in_image.map(|c| (c[0], c[1])))?;
        Ok(d)
    }

    /// The true pose: (x, y, z, heading, forward velocity, lateral velocity).
    fn truth(&self) -> (f64, f64, f64, f64, f64, f64) {
        let p = self.inner.truth().expect("the simulator knows its pose");
        (p.position[0], p.position[1], p.position[2], p.heading, p.forward_velocity, p.lateral_velocity)
    }

    /// "collision" or "out_of_region" once one happened (the simulator then stops), else None.
    fn event(&self) -> Option<&'static str> {
        self.inner.event().map(|e| match e {
            VehicleEvent::Collision => "collision",
            VehicleEvent::OutOfRegion => "out_of_region",
            VehicleEvent::Preempted => "preempted",
        })
    }
}

/// An operator's abort switch for a flight: `abort()` lands the vehicle and ends the mission.
#[pyclass(name = "MissionAbort", module = "ubnav._core", frozen)]
#[derive(Default)]
pub struct PyMissionAbort {
    pub(crate) flag: Arc<AtomicBool>,
}

#[pymethods]
impl PyMissionAbort {
    #[new]
    fn new() -> Self {
        Self::default()
    }

    fn abort(&self) {
        self.flag.store(true, Ordering::Relaxed);
    }

    #[getter]
    fn aborted(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }
}

/// Flies `scenario` on the MAVLink vehicle at `connection` in real time, the target prior
/// centred at `target`; returns the mission record as JSON text. `observer` sees the mission
/// while it flies, as in `simulate_mission`. Ctrl-C (or `abort.abort()`) lands the vehicle and
/// ends the mission as `aborted`. `camera` (see `camera.rs`) reads the tags and the target from
/// the vehicle's own cameras instead of LANDING_TARGET messages.
#[pyfunction]
#[pyo3(signature = (scenario, connection, target, *, solver = "pomcp", seed = 0, planning_time = None, simulations = None, threads = 1, abort = None, observer = None, camera = None))]
#[allow(clippy::too_many_arguments)]
pub fn fly_vehicle(py: Python<'_>, scenario: &PyScenario, connection: &str, target: &Bound<'_, PyAny>, solver: &str, seed: i128, planning_time: Option<f64>, simulations: Option<&Bound<'_, PyAny>>, threads: i128, abort: Option<&PyMissionAbort>, observer: Option<Py<PyAny>>, camera: Option<Py<PyAny>>) -> PyResult<String> {
    let (seed, simulations, threads): (u64, Option<u64>, usize) = (fit("seed", seed)?, opt_int("simulations", simulations)?, fit("threads", threads)?);
    let target = point("target", target)?;
    let solver = SolverKind::parse(solver).map_err(pyo3::exceptions::PyValueError::new_err)?;
    let budget = if planning_time.is_none() && simulations.is_none() { None } else { Some(budget_from(planning_time, simulations)?) };
    if let Some(problem) = ubnav_core::solvers::search::threads_problem(threads) {
        return Err(pyo3::exceptions::PyValueError::new_err(problem));
    }
    let options = SimulationOptions { solver, budget, threads, seed, clock: Clock::Realtime };
    let flag = abort.map_or_else(|| Arc::new(AtomicBool::new(false)), |a| a.flag.clone());
    let (sc, mission_flag) = (&scenario.inner, flag.clone());
    let mut observer = observer.map(|o| PyObserver::new(o, flag.clone()));
    let mut camera = camera.map(|c| PyCamera::new(py, c, flag.clone())).transpose()?;
    let flown = interruptible(py, &flag, || {
        let camera = camera.as_mut().map(|(c, rate)| (c as &mut dyn Camera, *rate));
        ubnav_mavlink::fly_vehicle_seen(connection, sc, vec3(target), &options, camera, observer.as_mut().map(|o| o as &mut dyn MissionObserver), mission_flag)
    })?;
    let interrupt = observer.and_then(PyObserver::into_interrupt);
    match (flown, interrupt) {
        (Ok(record), _) => Ok(record.to_json()),
        (Err(_), Some(interrupt)) => Err(interrupt),
        (Err(FlightError::Vehicle(e)), None) => Err(VehicleError::new_err(e.to_string())),
        (Err(FlightError::Runtime(e)), None) => Err(runtime_error(e)),
    }
}

/// Checks a vehicle connection string (`udp:HOST:PORT`, …) without opening it: a VehicleError
/// naming the problem, so that `ubnav run --vehicle` refuses a bad one before writing anything.
#[pyfunction]
pub fn check_connection(connection: &str) -> PyResult<()> {
    ubnav_mavlink::mavlink_address(connection).map(|_| ()).map_err(|e| VehicleError::new_err(e.to_string()))
}
