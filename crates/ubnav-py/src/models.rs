//! The one dispatch from a Python argument to a core model: a core model object, a benchmark
//! problem name (`tiger`, `rocksample-N-K`, `tag`, `uav:SCENARIO[#T]`), or any Python object
//! implementing the model protocol (the slower path).

use std::sync::Arc;

use pyo3::prelude::*;
use ubnav_core::evaluation::Problem;
use ubnav_core::models::uav::UavModel;

use ubnav_core::scenario::Scenario;

use crate::benchmark::PyBenchmarkModel;
use crate::errors::scenario_error;
use crate::pymodel::PythonModel;
use crate::uav::PyUavModel;

#[derive(Clone)]
pub enum AnyModel {
    Uav(Arc<UavModel>),
    Benchmark(Arc<Problem>),
    Python(Arc<PythonModel>),
}

impl AnyModel {
    pub fn from_py(obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(m) = obj.cast::<PyUavModel>() {
            return Ok(AnyModel::Uav(m.get().inner.clone()));
        }
        if let Ok(m) = obj.cast::<PyBenchmarkModel>() {
            return Ok(AnyModel::Benchmark(m.get().inner.clone()));
        }
        if let Ok(name) = obj.extract::<String>() {
            return Ok(match Problem::parse(&name).map_err(scenario_error)? {
                Problem::Uav(m) => AnyModel::Uav(Arc::new(m)),
                problem => AnyModel::Benchmark(Arc::new(problem)),
            });
        }
        Ok(AnyModel::Python(Arc::new(PythonModel::new(obj)?)))
    }

    /// The scenario whose `[planner]` section a UAV model's solvers follow by default.
    pub fn scenario(&self) -> Option<&Scenario> {
        match self {
            AnyModel::Uav(m) => Some(m.scenario()),
            AnyModel::Benchmark(p) => p.scenario(),
            AnyModel::Python(_) => None,
        }
    }
}

/// Runs `$body` with `$m` bound to a `&` of the concrete model, whatever its kind.
macro_rules! with_any_model {
    ($model:expr, $m:ident => $body:expr) => {
        match $model {
            $crate::models::AnyModel::Uav(arc) => {
                let $m = arc.as_ref();
                $body
            }
            $crate::models::AnyModel::Python(arc) => {
                let $m = arc.as_ref();
                $body
            }
            $crate::models::AnyModel::Benchmark(arc) => ubnav_core::with_problem!(arc.as_ref(), $m => $body),
        }
    };
}
pub(crate) use with_any_model;
