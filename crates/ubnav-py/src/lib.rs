//! The Python binding of ubnav-core: wrappers only. Logic lives in the core; errors are mapped
//! in `errors.rs`; models of every kind (core or Python-defined) meet the generic core
//! components through the one dispatch in `models.rs`.

mod args;
mod belief;
mod benchmark;
mod camera;
mod errors;
mod identify;
mod mission;
mod models;
mod observer;
mod planner;
mod pymodel;
mod rng;
mod scenario;
mod solver;
mod uav;
mod vehicle;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_THREADS", ubnav_core::solvers::search::MAX_THREADS)?;
    m.add("MAX_IDENTIFY_REPEATS", ubnav_mavlink::MAX_IDENTIFY_REPEATS)?;
    m.add("SOLVERS", pyo3::types::PyTuple::new(m.py(), ubnav_core::solvers::SolverKind::names())?)?;
    errors::register(m)?;
    m.add_class::<rng::PyRng>()?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_function(wrap_pyfunction!(scenario::builtin_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::defaults_toml, m)?)?;
    m.add_class::<uav::PyUavModel>()?;
    m.add_class::<uav::PyUavState>()?;
    m.add_class::<uav::PyUavObservation>()?;
    m.add_class::<belief::PyParticleBelief>()?;
    m.add_class::<benchmark::PyBenchmarkModel>()?;
    m.add_class::<benchmark::PyBenchmarkState>()?;
    m.add_class::<benchmark::PyBenchmarkObservation>()?;
    m.add_class::<planner::PyPlanner>()?;
    m.add("UAV_STATE_FIELDS", planner::UAV_STATE_FIELDS)?;
    m.add_function(wrap_pyfunction!(solver::solver_catalog, m)?)?;
    m.add_function(wrap_pyfunction!(solver::run_episode, m)?)?;
    m.add_function(wrap_pyfunction!(solver::measure_search, m)?)?;
    m.add_function(wrap_pyfunction!(solver::measure_model_steps, m)?)?;
    m.add_function(wrap_pyfunction!(solver::measure_preferred_actions, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::scenario_routes, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::geodesic_route, m)?)?;
    m.add_function(wrap_pyfunction!(solver::seconds_problem, m)?)?;
    m.add_function(wrap_pyfunction!(mission::simulate_mission, m)?)?;
    m.add_function(wrap_pyfunction!(mission::mission_record_schema, m)?)?;
    m.add_class::<vehicle::PySimVehicle>()?;
    m.add_class::<vehicle::PyMissionAbort>()?;
    m.add_function(wrap_pyfunction!(vehicle::fly_vehicle, m)?)?;
    m.add_function(wrap_pyfunction!(vehicle::check_connection, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify_simulated, m)?)?;
    m.add_function(wrap_pyfunction!(identify::response_from_log, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify_vehicle, m)?)?;
    Ok(())
}
