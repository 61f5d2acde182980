//! Solvers from Python: episodes and throughput on any model (core, benchmark or Python).

use std::time::Duration;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use ubnav_core::evaluation::{self, EpisodeResult, Knowledge, LeafValue, SolverChoices, Throughput};
use ubnav_core::solvers::{Budget, SolverError, SolverKind};

use crate::args::{fit, opt_int};
use crate::errors::model_error;
use crate::models::{AnyModel, with_any_model};

pub fn solver_error(e: SolverError) -> PyErr {
    match e {
        SolverError::Model(m) => model_error(m),
        SolverError::InvalidConfig(msg) => pyo3::exceptions::PyValueError::new_err(msg),
        other => crate::errors::ModelError::new_err(other.to_string()),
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

/// The solver choices of the Python arguments; `None` keeps the model's default (a UAV
/// model's scenario `[planner]` section, else the solver's).
pub fn settings_from(planning_time: Option<f64>, simulations: Option<&Bound<'_, PyAny>>, threads: i128, knowledge: Option<&str>, leaf: Option<&str>, exploration: Option<f64>, particles: Option<&Bound<'_, PyAny>>) -> PyResult<SolverChoices> {
    let simulations: Option<u64> = opt_int("simulations", simulations)?;
    let particles: Option<usize> = opt_int("particles", particles)?;
    if let Some(problem) = particles.and_then(ubnav_core::belief::particle_count_problem) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!("particles {problem}")));
    }
    let budget = (planning_time.is_some() || simulations.is_some()).then(|| budget_from(planning_time, simulations)).transpose()?;
    Ok(SolverChoices {
        budget,
        threads: fit("threads", threads)?,
        knowledge: knowledge.map(Knowledge::parse).transpose().map_err(pyo3::exceptions::PyValueError::new_err)?,
        leaf: leaf.map(LeafValue::parse).transpose().map_err(pyo3::exceptions::PyValueError::new_err)?,
        exploration,
        particles,
        seed: 0,
    })
}

fn solver_kind(solver: &str) -> PyResult<SolverKind> {
    SolverKind::parse(solver).map_err(pyo3::exceptions::PyValueError::new_err)
}

/// The registered solvers, for the CLI's choices and help: name, summary and the leaf value
/// each uses by default.
///
/// >>> from ubnav import _core
/// >>> [s["name"] for s in _core.solver_catalog()] == list(_core.SOLVERS)
/// True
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

/// One closed-loop episode: plan, act in the world simulated by the model, follow the
/// observation, until terminal or `max_steps`. A UAV model plans with its scenario's
/// `[planner]` settings unless told otherwise; other models need `planning_time` (s) or
/// `simulations`. Returns a dict (wall-clock figures under "timing"; with `history`, the
/// episode's states, actions, observations and rewards under "history"). `ubnav.run_episode`
/// wraps it, with the history as arrays.
///
/// >>> from ubnav import _core
/// >>> r = _core.run_episode("tiger", simulations=500, seed=0, max_steps=5, history=True)
/// >>> len(r["history"]["actions"]) == r["steps"]
/// True
#[pyfunction]
#[pyo3(signature = (model, *, solver = "pomcp", seed = 0, planning_time = None, simulations = None, threads = 1, max_steps = 200, knowledge = None, leaf = None, exploration = None, particles = None, history = false))]
#[allow(clippy::too_many_arguments)]
pub fn run_episode(py: Python<'_>, model: &Bound<'_, PyAny>, solver: &str, seed: i128, planning_time: Option<f64>, simulations: Option<&Bound<'_, PyAny>>, threads: i128, max_steps: i128, knowledge: Option<&str>, leaf: Option<&str>, exploration: Option<f64>, particles: Option<&Bound<'_, PyAny>>, history: bool) -> PyResult<Py<PyAny>> {
    let (seed, max_steps): (u64, usize) = (fit("seed", seed)?, fit("max_steps", max_steps)?);
    let model = AnyModel::from_py(model)?;
    let kind = solver_kind(solver)?;
    let settings = settings_from(planning_time, simulations, threads, knowledge, leaf, exploration, particles)?.settings(model.scenario()).map_err(solver_error)?;
    with_any_model!(&model, m => {
        let (result, h) = py.detach(|| evaluation::record_episode(kind, m, &settings, max_steps, seed)).map_err(solver_error)?;
        let d = episode_dict(py, &result)?;
        if history {
            d.bind(py).set_item("history", crate::planner::history_dict(py, m, &h)?)?;
        }
        Ok(d)
    })
}

/// Simulations (ABT: episodes) and model steps per second of one search of `seconds` from the
/// initial belief.
#[pyfunction]
#[pyo3(signature = (model, *, solver = "pomcp", seconds = 1.0, threads = 1, knowledge = "legal", seed = 0))]
pub fn measure_search(py: Python<'_>, model: &Bound<'_, PyAny>, solver: &str, seconds: f64, threads: i128, knowledge: &str, seed: i128) -> PyResult<Py<PyAny>> {
    let (threads, seed): (usize, u64) = (fit("threads", threads)?, fit("seed", seed)?);
    let model = AnyModel::from_py(model)?;
    let duration = duration_arg("seconds", seconds)?;
    // The solvers' own defaults, for every problem alike (the UAV's too): speeds compare.
    let knowledge = Some(Knowledge::parse(knowledge).map_err(pyo3::exceptions::PyValueError::new_err)?);
    let settings = SolverChoices { budget: Some(Budget::time(duration)), threads, knowledge, seed, ..SolverChoices::default() }.settings(None).map_err(solver_error)?;
    let kind = solver_kind(solver)?;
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

/// Preferred-action look-ups per second over states of random legal walks.
#[pyfunction]
#[pyo3(signature = (model, *, calls = 200_000, seed = 0))]
pub fn measure_preferred_actions(py: Python<'_>, model: &Bound<'_, PyAny>, calls: i128, seed: i128) -> PyResult<f64> {
    let (calls, seed): (usize, u64) = (fit("calls", calls)?, fit("seed", seed)?);
    let model = AnyModel::from_py(model)?;
    py.detach(|| with_any_model!(&model, m => evaluation::measure_preferred_actions(m, calls, seed))).map_err(model_error)
}

/// What is wrong with `seconds` as a time given on the command line (`must be …`), or None:
/// the core's rule, for the CLI's `--planning-time` and `--seconds`.
#[pyfunction]
pub fn seconds_problem(seconds: f64) -> Option<String> {
    ubnav_core::seconds::seconds_problem(seconds)
}
