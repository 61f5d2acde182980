//! The benchmark problems (Tiger, RockSample, Tag) as model objects, so that Python can
//! simulate their world and plan on them step by step. Their states and observations are
//! opaque values that compare and print (observations hash too).

use std::sync::Arc;

use pyo3::prelude::*;
use ubnav_core::Pomdp;
use ubnav_core::evaluation::Problem;
use ubnav_core::models::rocksample::{RockObservation, RockSampleState};
use ubnav_core::models::tag::{TagObservation, TagState};
use ubnav_core::models::tiger::{Door, TigerObservation};

use crate::args::int;
use crate::errors::{model_error, scenario_error};
use crate::rng::PyRng;

/// A state of a benchmark problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BenchmarkValue<T, R, G> {
    Tiger(T),
    RockSample(R),
    Tag(G),
}

pub type StateValue = BenchmarkValue<Door, RockSampleState, TagState>;
pub type ObservationValue = BenchmarkValue<TigerObservation, RockObservation, TagObservation>;

/// A state of a benchmark problem (opaque: compare, print).
///
/// >>> import ubnav
/// >>> tiger = ubnav.BenchmarkModel("tiger")
/// >>> tiger.sample_initial_state(ubnav.Rng(0)) == tiger.sample_initial_state(ubnav.Rng(0))
/// True
#[pyclass(name = "BenchmarkState", module = "ubnav._core", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyBenchmarkState(pub StateValue);

/// An observation of a benchmark problem (opaque: compare, hash, print).
///
/// >>> import ubnav
/// >>> tiger, rng = ubnav.BenchmarkModel("tiger"), ubnav.Rng(0)
/// >>> _, observation, _, _ = tiger.step(tiger.sample_initial_state(rng), 0, rng)
/// >>> repr(observation).startswith("BenchmarkObservation(Heard")
/// True
#[pyclass(name = "BenchmarkObservation", module = "ubnav._core", frozen, eq, hash)]
#[derive(Clone, PartialEq, Eq, Hash)]
pub struct PyBenchmarkObservation(pub ObservationValue);

fn inner_debug<T: std::fmt::Debug, R: std::fmt::Debug, G: std::fmt::Debug>(v: &BenchmarkValue<T, R, G>) -> String {
    match v {
        BenchmarkValue::Tiger(x) => format!("{x:?}"),
        BenchmarkValue::RockSample(x) => format!("{x:?}"),
        BenchmarkValue::Tag(x) => format!("{x:?}"),
    }
}

#[pymethods]
impl PyBenchmarkState {
    fn __repr__(&self) -> String {
        format!("BenchmarkState({})", inner_debug(&self.0))
    }
}

#[pymethods]
impl PyBenchmarkObservation {
    fn __repr__(&self) -> String {
        format!("BenchmarkObservation({})", inner_debug(&self.0))
    }
}

/// A benchmark problem by its command-line name: `tiger`, `rocksample-N-K` or `tag`.
///
/// >>> import ubnav
/// >>> tiger = ubnav.BenchmarkModel("tiger")
/// >>> rng = ubnav.Rng(0)
/// >>> state, observation, reward, terminal = tiger.step(tiger.sample_initial_state(rng), 0, rng)
/// >>> tiger.action_names[0], reward, terminal
/// ('listen', -1.0, False)
#[pyclass(name = "BenchmarkModel", module = "ubnav._core", frozen)]
pub struct PyBenchmarkModel {
    pub name: String,
    pub inner: Arc<Problem>,
}

/// Runs `$body` with `$m` bound to the problem's model and `$wrap` to the constructor of its
/// variant of [`BenchmarkValue`].
macro_rules! with_benchmark {
    ($problem:expr, $m:ident, $wrap:ident => $body:expr) => {
        match $problem {
            Problem::Tiger($m) => {
                use BenchmarkValue::Tiger as $wrap;
                $body
            }
            Problem::RockSample($m) => {
                use BenchmarkValue::RockSample as $wrap;
                $body
            }
            Problem::Tag($m) => {
                use BenchmarkValue::Tag as $wrap;
                $body
            }
            Problem::Uav(_) => unreachable!("BenchmarkModel refuses UAV problems"),
        }
    };
}

fn wrong_problem() -> PyErr {
    pyo3::exceptions::PyTypeError::new_err("a state or observation of another problem")
}

#[pymethods]
impl PyBenchmarkModel {
    /// `name`: `tiger`, `rocksample-N-K` or `tag` (a UAV problem is a `UavModel`).
    #[new]
    fn new(name: &str) -> PyResult<Self> {
        let problem = Problem::parse(name).map_err(scenario_error)?;
        if matches!(problem, Problem::Uav(_)) {
            return Err(pyo3::exceptions::PyValueError::new_err("BenchmarkModel takes tiger, rocksample-N-K or tag; a UAV problem is UavModel(load_scenario(...), target)"));
        }
        Ok(Self { name: name.to_string(), inner: Arc::new(problem) })
    }

    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    #[getter]
    fn num_actions(&self) -> usize {
        ubnav_core::with_problem!(self.inner.as_ref(), m => m.num_actions())
    }

    #[getter]
    fn action_names(&self) -> Vec<String> {
        ubnav_core::with_problem!(self.inner.as_ref(), m => (0..m.num_actions()).map(|a| m.action_name(a)).collect())
    }

    #[getter]
    fn discount(&self) -> f64 {
        ubnav_core::with_problem!(self.inner.as_ref(), m => m.discount())
    }

    #[getter]
    fn reward_range(&self) -> (f64, f64) {
        ubnav_core::with_problem!(self.inner.as_ref(), m => m.reward_range())
    }

    /// A state drawn from the initial belief.
    fn sample_initial_state(&self, rng: &PyRng) -> PyResult<PyBenchmarkState> {
        with_benchmark!(self.inner.as_ref(), m, Wrap => rng.with(|r| m.sample_initial_state(r)).map(|s| PyBenchmarkState(Wrap(s))).map_err(model_error))
    }

    /// One generative step: (next_state, observation, reward, terminal).
    fn step(&self, state: &PyBenchmarkState, action: &Bound<'_, PyAny>, rng: &PyRng) -> PyResult<(PyBenchmarkState, PyBenchmarkObservation, f64, bool)> {
        let action: usize = int("action", action)?;
        with_benchmark!(self.inner.as_ref(), m, Wrap => {
            let Wrap(s) = state.0 else { return Err(wrong_problem()) };
            let step = rng.with(|r| m.step(&s, action, r)).map_err(model_error)?;
            Ok((PyBenchmarkState(Wrap(step.state)), PyBenchmarkObservation(Wrap(step.observation)), step.reward, step.terminal))
        })
    }

    fn __repr__(&self) -> String {
        format!("BenchmarkModel({:?})", self.name)
    }
}
