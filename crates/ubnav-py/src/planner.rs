//! Step-by-step planning from Python: a core solver (POMCP or ABT) over any model, asked for
//! the action of its current belief and told the real action and observation, as the mission
//! runtime and the episodes do in the core.

use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use ubnav_core::belief::ParticleBelief;
use ubnav_core::evaluation::{EpisodeHistory, Problem};
use ubnav_core::models::rocksample::RockSample;
use ubnav_core::models::tag::Tag;
use ubnav_core::models::tiger::Tiger;
use ubnav_core::models::uav::{UavModel, UavObservation, UavState};
use ubnav_core::solvers::{AnySolver, Budget, OnlineSolver, PlanStats, SolverError, SolverKind, SolverSettings, UpdateReport};
use ubnav_core::{ActionId, Pomdp};

use crate::benchmark::{BenchmarkValue, PyBenchmarkObservation, PyBenchmarkState};
use crate::models::AnyModel;
use crate::pymodel::{PyObj, PyObservation, PythonModel};
use crate::rng::PyRng;
use crate::solver::solver_error;
use crate::uav::{PyUavObservation, PyUavState};

/// How a model's states and observations cross to Python and back.
pub trait PyTypes: Pomdp {
    /// An observation given from Python (as the model's `step` returns it).
    fn observation_from(&self, obs: &Bound<'_, PyAny>) -> PyResult<Self::Observation>;
    fn observation_to(&self, py: Python<'_>, obs: &Self::Observation) -> PyResult<Py<PyAny>>;
    fn state_to(&self, py: Python<'_>, state: &Self::State) -> PyResult<Py<PyAny>>;
    /// A state as a row of numbers, for models whose states are vectors.
    fn state_row(&self, _state: &Self::State) -> Option<Vec<f64>> {
        None
    }
}

/// Shared and borrowed models cross as the model does.
macro_rules! forward_py_types {
    ($($wrapper:ty),*) => {$(
        impl<M: PyTypes + ?Sized> PyTypes for $wrapper {
            fn observation_from(&self, obs: &Bound<'_, PyAny>) -> PyResult<Self::Observation> {
                (**self).observation_from(obs)
            }
            fn observation_to(&self, py: Python<'_>, obs: &Self::Observation) -> PyResult<Py<PyAny>> {
                (**self).observation_to(py, obs)
            }
            fn state_to(&self, py: Python<'_>, state: &Self::State) -> PyResult<Py<PyAny>> {
                (**self).state_to(py, state)
            }
            fn state_row(&self, state: &Self::State) -> Option<Vec<f64>> {
                (**self).state_row(state)
            }
        }
    )*};
}
forward_py_types!(Arc<M>, &M);

impl PyTypes for UavModel {
    fn observation_from(&self, obs: &Bound<'_, PyAny>) -> PyResult<UavObservation> {
        let o = obs.cast::<PyUavObservation>().map_err(|_| pyo3::exceptions::PyTypeError::new_err("the UAV model's observations are UavObservation objects, as its step returns them"))?;
        Ok((&*o.get()).into())
    }
    fn observation_to(&self, py: Python<'_>, obs: &UavObservation) -> PyResult<Py<PyAny>> {
        Ok(Py::new(py, PyUavObservation::from(*obs))?.into_any())
    }
    fn state_to(&self, py: Python<'_>, state: &UavState) -> PyResult<Py<PyAny>> {
        Ok(Py::new(py, PyUavState::from(*state))?.into_any())
    }
    fn state_row(&self, s: &UavState) -> Option<Vec<f64>> {
        Some(uav_row(s))
    }
}

/// The columns of a UAV state row (`UavState.FIELDS` in Python).
pub const UAV_STATE_FIELDS: [&str; 9] = ["x", "y", "z", "heading", "forward_velocity", "lateral_velocity", "target_x", "target_y", "target_z"];

pub fn uav_row(s: &UavState) -> Vec<f64> {
    let [x, y, z] = s.position;
    let [tx, ty, tz] = s.target;
    vec![x, y, z, s.heading, s.forward_velocity, s.lateral_velocity, tx, ty, tz]
}

impl PyTypes for PythonModel {
    fn observation_from(&self, obs: &Bound<'_, PyAny>) -> PyResult<PyObservation> {
        PyObservation::new(obs)
    }
    fn observation_to(&self, py: Python<'_>, obs: &PyObservation) -> PyResult<Py<PyAny>> {
        Ok(obs.obj.clone_ref(py))
    }
    fn state_to(&self, py: Python<'_>, state: &PyObj) -> PyResult<Py<PyAny>> {
        Ok(state.0.clone_ref(py))
    }
}

macro_rules! benchmark_types {
    ($model:ty, $variant:ident) => {
        impl PyTypes for $model {
            fn observation_from(&self, obs: &Bound<'_, PyAny>) -> PyResult<Self::Observation> {
                match obs.cast::<PyBenchmarkObservation>().map(|o| o.get().0) {
                    Ok(BenchmarkValue::$variant(o)) => Ok(o),
                    _ => Err(pyo3::exceptions::PyTypeError::new_err(concat!("expected an observation of ", stringify!($variant), ", as its step returns them"))),
                }
            }
            fn observation_to(&self, py: Python<'_>, obs: &Self::Observation) -> PyResult<Py<PyAny>> {
                Ok(Py::new(py, PyBenchmarkObservation(BenchmarkValue::$variant(*obs)))?.into_any())
            }
            fn state_to(&self, py: Python<'_>, state: &Self::State) -> PyResult<Py<PyAny>> {
                Ok(Py::new(py, PyBenchmarkState(BenchmarkValue::$variant(*state)))?.into_any())
            }
        }
    };
}
benchmark_types!(Tiger, Tiger);
benchmark_types!(RockSample, RockSample);
benchmark_types!(Tag, Tag);

/// A solver of any model, seen from Python.
trait DynPlanner: Send + Sync {
    fn plan(&mut self) -> Result<ubnav_core::solvers::Plan, SolverError>;
    fn update(&mut self, action: ActionId, observation: &Bound<'_, PyAny>) -> PyResult<UpdateReport>;
    fn reset_initial(&mut self, particles: usize, rng: &PyRng) -> PyResult<()>;
    fn set_budget(&mut self, budget: Budget) -> Result<(), SolverError>;
    fn belief(&self, py: Python<'_>) -> PyResult<(Vec<Py<PyAny>>, Option<Vec<Vec<f64>>>)>;
    fn num_actions(&self) -> usize;
    fn action_name(&self, action: ActionId) -> String;
}

impl<S> DynPlanner for S
where
    S: OnlineSolver + Send + Sync,
    S::Model: PyTypes,
    <S::Model as Pomdp>::Observation: Send + Sync,
{
    fn plan(&mut self) -> Result<ubnav_core::solvers::Plan, SolverError> {
        OnlineSolver::plan(self)
    }

    fn update(&mut self, action: ActionId, obs: &Bound<'_, PyAny>) -> PyResult<UpdateReport> {
        self.model().check_action(action).map_err(crate::errors::model_error)?;
        let observation = self.model().observation_from(obs)?;
        let py = obs.py();
        py.detach(|| OnlineSolver::update(self, action, &observation)).map_err(solver_error)
    }

    fn reset_initial(&mut self, particles: usize, rng: &PyRng) -> PyResult<()> {
        let belief = rng.with(|r| ParticleBelief::initial(self.model(), particles, r)).map_err(crate::errors::model_error)?;
        self.reset(belief).map_err(solver_error)
    }

    fn set_budget(&mut self, budget: Budget) -> Result<(), SolverError> {
        OnlineSolver::set_budget(self, budget)
    }

    fn belief(&self, py: Python<'_>) -> PyResult<(Vec<Py<PyAny>>, Option<Vec<Vec<f64>>>)> {
        let model = self.model();
        let particles = self.belief().particles();
        let rows: Option<Vec<Vec<f64>>> = particles.iter().map(|s| model.state_row(s)).collect();
        let states = if rows.is_some() { Vec::new() } else { particles.iter().map(|s| model.state_to(py, s)).collect::<PyResult<_>>()? };
        Ok((states, rows))
    }

    fn num_actions(&self) -> usize {
        self.model().num_actions()
    }

    fn action_name(&self, action: ActionId) -> String {
        self.model().action_name(action)
    }
}

fn boxed<M>(model: Arc<M>, kind: SolverKind, settings: &SolverSettings) -> Result<Box<dyn DynPlanner>, SolverError>
where
    M: PyTypes + Send + Sync + 'static,
    M::State: Send + Sync,
    M::Observation: Send + Sync,
{
    Ok(Box::new(AnySolver::new(kind, model, settings)?))
}

fn build(model: &AnyModel, kind: SolverKind, settings: &SolverSettings) -> Result<Box<dyn DynPlanner>, SolverError> {
    match model {
        AnyModel::Uav(m) => boxed(m.clone(), kind, settings),
        AnyModel::Python(m) => boxed(m.clone(), kind, settings),
        AnyModel::Benchmark(p) => match p.as_ref() {
            Problem::Tiger(m) => boxed(Arc::new(m.clone()), kind, settings),
            Problem::RockSample(m) => boxed(Arc::new(m.clone()), kind, settings),
            Problem::Tag(m) => boxed(Arc::new(m.clone()), kind, settings),
            Problem::Uav(m) => boxed(Arc::new(m.clone()), kind, settings),
        },
    }
}

/// A solver (POMCP or ABT) planning step by step on a model; `ubnav.Planner` wraps it.
///
/// >>> from ubnav import _core
/// >>> p = _core.Planner("tiger", simulations=200)
/// >>> p.plan() in (0, 1, 2), p.stats["simulations"]
/// (True, 200)
#[pyclass(name = "Planner", module = "ubnav._core")]
pub struct PyPlanner {
    inner: Box<dyn DynPlanner>,
    particles: usize,
    solver: &'static str,
    last: Option<PlanStats>,
}

#[pymethods]
impl PyPlanner {
    #[new]
    #[pyo3(signature = (model, *, solver = "pomcp", seed = 0, planning_time = None, simulations = None, threads = 1, knowledge = None, leaf = None, exploration = None, particles = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(model: &Bound<'_, PyAny>, solver: &str, seed: i128, planning_time: Option<f64>, simulations: Option<&Bound<'_, PyAny>>, threads: i128, knowledge: Option<&str>, leaf: Option<&str>, exploration: Option<f64>, particles: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let model = AnyModel::from_py(model)?;
        let kind = SolverKind::parse(solver).map_err(pyo3::exceptions::PyValueError::new_err)?;
        let mut choices = crate::solver::settings_from(planning_time, simulations, threads, knowledge, leaf, exploration, particles)?;
        choices.seed = ubnav_core::evaluation::solver_seed(crate::args::fit("seed", seed)?);
        let settings = choices.settings(model.scenario()).map_err(solver_error)?;
        let inner = build(&model, kind, &settings).map_err(solver_error)?;
        Ok(Self { inner, particles: settings.initial_particles, solver: kind.name(), last: None })
    }

    /// Searches from the current belief within the budget; returns the best action.
    fn plan(&mut self, py: Python<'_>) -> PyResult<ActionId> {
        let inner = &mut self.inner;
        let plan = py.detach(|| inner.plan()).map_err(solver_error)?;
        self.last = Some(plan.stats);
        Ok(plan.action)
    }

    /// Follows the real `action` and `observation`; returns how the belief was rebuilt.
    fn update<'py>(&mut self, py: Python<'py>, action: &Bound<'py, PyAny>, observation: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let action: usize = crate::args::int("action", action)?;
        let report = self.inner.update(action, observation)?;
        to_py(py, &report)
    }

    /// Forgets the search and restarts from fresh samples of the initial belief drawn with `rng`.
    #[pyo3(signature = (rng, particles = None))]
    fn reset(&mut self, rng: &PyRng, particles: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let n: Option<usize> = crate::args::opt_int("particles", particles)?;
        let n = n.unwrap_or(self.particles);
        if let Some(problem) = ubnav_core::belief::particle_count_problem(n) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!("particles {problem}")));
        }
        self.last = None;
        self.inner.reset_initial(n, rng)
    }

    /// Changes the budget of later plans (one of them, or both).
    #[pyo3(signature = (*, planning_time = None, simulations = None))]
    fn set_budget(&mut self, planning_time: Option<f64>, simulations: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let budget = crate::solver::budget_from(planning_time, crate::args::opt_int("simulations", simulations)?)?;
        self.inner.set_budget(budget).map_err(solver_error)
    }

    /// The current belief's particles: (states, rows), rows a list of number rows for models
    /// whose states are vectors (then states is empty).
    fn belief_particles(&self, py: Python<'_>) -> PyResult<(Vec<Py<PyAny>>, Option<Vec<Vec<f64>>>)> {
        self.inner.belief(py)
    }

    /// The statistics of the last plan as a dict, or None before the first.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let Some(stats) = &self.last else { return Ok(None) };
        let d = to_py(py, stats)?;
        d.set_item("planning_seconds", stats.elapsed.as_secs_f64())?;
        Ok(Some(d))
    }

    #[getter]
    fn solver(&self) -> &'static str {
        self.solver
    }

    #[getter]
    fn num_actions(&self) -> usize {
        self.inner.num_actions()
    }

    fn action_name(&self, action: &Bound<'_, PyAny>) -> PyResult<String> {
        let action: usize = crate::args::int("action", action)?;
        Ok(self.inner.action_name(action))
    }
}

/// A serialisable core value as Python data (through JSON).
pub fn to_py<'py, T: serde::Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_string(value).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (json,))
}

/// An episode's history as a dict of lists: "states" (number rows when the model's states are
/// vectors), "actions", "observations", "rewards".
pub fn history_dict<'py, M: PyTypes>(py: Python<'py>, model: &M, h: &EpisodeHistory<M::State, M::Observation>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let rows: Option<Vec<Vec<f64>>> = h.states.iter().map(|s| model.state_row(s)).collect();
    match rows {
        Some(rows) => d.set_item("states", rows)?,
        None => d.set_item("states", h.states.iter().map(|s| model.state_to(py, s)).collect::<PyResult<Vec<_>>>()?)?,
    }
    d.set_item("actions", &h.actions)?;
    d.set_item("observations", h.observations.iter().map(|o| model.observation_to(py, o)).collect::<PyResult<Vec<_>>>()?)?;
    d.set_item("rewards", &h.rewards)?;
    Ok(d)
}
