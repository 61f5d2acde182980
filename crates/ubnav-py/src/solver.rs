//! Solvers from Python: episodes and throughput on any model (core, benchmark or Python).

use std::time::Duration;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use ubnav_core::evaluation::{self, EpisodeResult, Knowledge, LeafValue, Throughput};
use ubnav_core::solvers::{Budget, SolverError, SolverKind, SolverSettings};

use crate::args::{fit, opt_int};
use crate::errors::model_error;
use crate::models::{AnyModel, with_any_model};

pub fn solver_error(e: SolverError) -> PyErr {
    match e {
        SolverError::Model(m) => model_error(m),
        SolverError::InvalidConfig(msg) => pyo3::exceptions::PyValueError::new_err(msg),
        other => crate::errors::UbnavModelError::new_err(other.to_string()),
    }
}

/// `seconds` of the argument `name` as a Duration, or a ValueError naming it.
pub fn duration_arg(name: &str, seconds: f64) -> PyResult<Duration> {
    ubnav_core::seconds::duration(name, seconds).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
}

pub fn budget_from(planning_time: Option<f64>, simulations: Option<u64>) -> PyResult<Budget> {
    let b = Budget { time: planning_time.map(|t| duration_arg("planning_time", t)).transpose()?, simulations };
    b.validate().map_err(solver_error)?;
    Ok(b)
}

/// The solver and its settings for the benchmark problems, with the knowledge level. `leaf`:
/// "rollout" or "heuristic"; `None` keeps the solver's default.
#[allow(clippy::too_many_arguments)]
fn solver_settings(solver: &str, budget: Budget, threads: usize, knowledge: &str, leaf: Option<&str>, exploration: Option<f64>, particles: usize, seed: u64) -> PyResult<(SolverKind, SolverSettings)> {
    let kind = SolverKind::parse(solver).map_err(pyo3::exceptions::PyValueError::new_err)?;
    let knowledge = Knowledge::parse(knowledge).map_err(pyo3::exceptions::PyValueError::new_err)?;
    let leaf = leaf.map(LeafValue::parse).transpose().map_err(pyo3::exceptions::PyValueError::new_err)?;
    let mut settings = SolverSettings { exploration, use_heuristic: leaf.map(LeafValue::uses_heuristic), ..SolverSettings::new(budget, threads, seed, particles) };
    knowledge.apply(&mut settings);
    Ok((kind, settings))
}

/// The registered solvers, for the CLI's choices and help: name, summary and the leaf value
/// each uses by default.
#[pyfunction]
pub fn solver_catalog(py: Python<'_>) -> PyResult<Vec<Py<PyAny>>> {
    SolverKind::ALL
        .iter()
        .map(|&kind| {
            let d = PyDict::new(py);
            d.set_item("name", kind.name())?;
            d.set_item("summary", kind.summary())?;
            d.set_item("leaf", if kind.heuristic_leaves_by_default() { "heuristic" } else { "rollout" })?;
            Ok(d.into_any().unbind())
        })
        .collect()
}

fn episode_dict(py: Python<'_>, r: &EpisodeResult) -> PyResult<Py<PyAny>> {
    let d = PyDict::new(py);
    d.set_item("discounted_return", r.discounted_return)?;
    d.set_item("undiscounted_return", r.undiscounted_return)?;
    d.set_item("steps", r.steps)?;
    d.set_item("terminal", r.terminal)?;
    d.set_item("simulations", r.simulations)?;
    d.set_item("model_steps", r.model_steps)?;
    d.set_item("belief_resets", r.belief_resets)?;
    let timing = PyDict::new(py);
    timing.set_item("planning_seconds", r.planning_time.as_secs_f64())?;
    d.set_item("timing", timing)?;
    Ok(d.into_any().unbind())
}

fn throughput_dict(py: Python<'_>, t: &Throughput) -> PyResult<Py<PyAny>> {
    let d = PyDict::new(py);
    d.set_item("simulations_per_second", t.simulations_per_second)?;
    d.set_item("model_steps_per_second", t.model_steps_per_second)?;
    d.set_item("simulations", t.simulations)?;
    d.set_item("seconds", t.seconds)?;
    d.set_item("bytes_per_entry", t.bytes_per_entry)?;
    Ok(d.into_any().unbind())
}

/// One closed-loop episode with the chosen solver: plan, act in the simulated world, follow the
/// observation, until terminal or `max_steps`. Give `planning_time` (s) and/or `simulations`.
/// Returns a dict (wall-clock figures under "timing").
#[pyfunction]
#[pyo3(signature = (model, *, solver = "pomcp", seed = 0, planning_time = None, simulations = None, threads = 1, max_steps = 200, knowledge = "legal", leaf = None, exploration = None, particles = 1000))]
#[allow(clippy::too_many_arguments)]
pub fn run_episode(py: Python<'_>, model: &Bound<'_, PyAny>, solver: &str, seed: i128, planning_time: Option<f64>, simulations: Option<&Bound<'_, PyAny>>, threads: i128, max_steps: i128, knowledge: &str, leaf: Option<&str>, exploration: Option<f64>, particles: i128) -> PyResult<Py<PyAny>> {
    let (seed, simulations): (u64, Option<u64>) = (fit("seed", seed)?, opt_int("simulations", simulations)?);
    let (threads, max_steps, particles): (usize, usize, usize) = (fit("threads", threads)?, fit("max_steps", max_steps)?, fit("particles", particles)?);
    let model = AnyModel::from_py(model)?;
    if let Some(problem) = ubnav_core::belief::particle_count_problem(particles) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!("particles {problem}")));
    }
    let (kind, settings) = solver_settings(solver, budget_from(planning_time, simulations)?, threads, knowledge, leaf, exploration, particles, 0)?;
    let result = py.detach(|| with_any_model!(&model, m => evaluation::run_solver_episode(kind, m, &settings, max_steps, seed))).map_err(solver_error)?;
    episode_dict(py, &result)
}

/// Simulations (ABT: episodes) and model steps per second of one search of `seconds` from the
/// initial belief.
#[pyfunction]
#[pyo3(signature = (model, *, solver = "pomcp", seconds = 1.0, threads = 1, knowledge = "legal", seed = 0))]
pub fn measure_search(py: Python<'_>, model: &Bound<'_, PyAny>, solver: &str, seconds: f64, threads: i128, knowledge: &str, seed: i128) -> PyResult<Py<PyAny>> {
    let (threads, seed): (usize, u64) = (fit("threads", threads)?, fit("seed", seed)?);
    let model = AnyModel::from_py(model)?;
    let duration = duration_arg("seconds", seconds)?;
    let (kind, settings) = solver_settings(solver, Budget::time(duration), threads, knowledge, None, None, 1000, seed)?;
    let t = py.detach(|| with_any_model!(&model, m => evaluation::measure_search(kind, m, &settings, duration))).map_err(solver_error)?;
    throughput_dict(py, &t)
}

/// Generative-model steps per second with uniformly random legal actions.
#[pyfunction]
#[pyo3(signature = (model, *, steps = 1_000_000, seed = 0))]
pub fn measure_model_steps(py: Python<'_>, model: &Bound<'_, PyAny>, steps: i128, seed: i128) -> PyResult<Py<PyAny>> {
    let (steps, seed): (u64, u64) = (fit("steps", steps)?, fit("seed", seed)?);
    let model = AnyModel::from_py(model)?;
    let t = py.detach(|| with_any_model!(&model, m => evaluation::measure_model_steps(m, steps, seed))).map_err(model_error)?;
    throughput_dict(py, &t)
}

/// What is wrong with `seconds` as a time given on the command line (`must be …`), or None:
/// the core's rule, for the CLI's `--planning-time` and `--seconds`.
#[pyfunction]
pub fn seconds_problem(seconds: f64) -> Option<String> {
    ubnav_core::seconds::seconds_problem(seconds)
}
