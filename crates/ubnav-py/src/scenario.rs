//! Scenario files from Python.

use pyo3::prelude::*;
use ubnav_core::ScenarioError;
use ubnav_core::scenario::{self, Scenario};

use crate::errors::scenario_error;

/// A validated scenario: a file laid over the paper's defaults.
///
/// >>> import ubnav
/// >>> s = ubnav.Scenario.builtin("paper-five-obstacles")
/// >>> s.name, len(s.target_locations)
/// ('paper-five-obstacles', 4)
/// >>> ubnav.Scenario.from_toml(s.to_toml()).to_toml() == s.to_toml()
/// True
#[pyclass(name = "Scenario", module = "ubnav._core", frozen)]
pub struct PyScenario {
    pub inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Reads and validates a scenario file. Raises ScenarioError naming the field and problem.
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        Scenario::load(&path).map(|inner| Self { inner }).map_err(scenario_error)
    }

    /// Parses and validates scenario text; `source` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_toml(text: &str, source: &str) -> PyResult<Self> {
        Scenario::from_toml(text, source).map(|inner| Self { inner }).map_err(scenario_error)
    }

    /// One of the scenarios shipped with ubnav (see `builtin_scenarios()`).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        let text = scenario::builtin(name).ok_or_else(|| {
            let names: Vec<&str> = scenario::BUILTIN.iter().map(|(n, _)| *n).collect();
            scenario_error(ScenarioError::new("Scenario.builtin", "name", format!("no built-in scenario `{name}`; the built-in scenarios are {}", names.join(", "))))
        })?;
        Self::from_toml(text, name)
    }

    #[getter]
    fn name(&self) -> &str {
        &self.inner.scenario.name
    }

    #[getter]
    fn description(&self) -> &str {
        &self.inner.scenario.description
    }

    /// The believed target locations the scenario is flown with.
    #[getter]
    fn target_locations(&self) -> Vec<(f64, f64, f64)> {
        self.inner.target.locations.iter().map(|p| (p[0], p[1], p[2])).collect()
    }

    /// The whole scenario, defaults filled in, as TOML.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The whole scenario, defaults filled in, as JSON.
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    fn __repr__(&self) -> String {
        format!("Scenario({:?}, {} obstacles, {} targets)", self.inner.scenario.name, self.inner.obstacles.len(), self.inner.target.locations.len())
    }
}

/// The built-in scenarios as (name, TOML text) pairs.
///
/// >>> import ubnav
/// >>> [name for name, _ in ubnav.builtin_scenarios()]
/// ['paper-five-obstacles', 'paper-four-obstacles-tags']
#[pyfunction]
pub fn builtin_scenarios() -> Vec<(&'static str, &'static str)> {
    scenario::BUILTIN.to_vec()
}

/// The defaults every scenario is laid over (the paper's numbers), as TOML text.
///
/// >>> import ubnav
/// >>> "planning_time = 1.0" in ubnav.defaults_toml()
/// True
#[pyfunction]
pub fn defaults_toml() -> &'static str {
    scenario::DEFAULTS_TOML
}

/// The geodesic route of the planner's sphere from `uav.start` to each target location: a list
/// of dicts (target, length, straight, points, cells, build_seconds). Raises ScenarioError
/// naming the first location no route reaches.
///
/// >>> import ubnav
/// >>> routes = ubnav._core.scenario_routes(ubnav.Scenario.builtin("paper-five-obstacles"))
/// >>> [round(r["straight"], 2) for r in routes]
/// [3.16, 6.28, 2.05, 5.81]
/// >>> all(r["length"] >= r["straight"] for r in routes)
/// True
#[pyfunction]
pub fn scenario_routes<'py>(py: Python<'py>, scenario: &PyScenario) -> PyResult<Bound<'py, PyAny>> {
    let routes = py.detach(|| ubnav_core::models::uav::geodesic::routes(&scenario.inner)).map_err(scenario_error)?;
    let json = serde_json::to_string(&routes).expect("routes serialise");
    py.import("json")?.call_method1("loads", (json,))
}

/// The geodesic route of the planner's sphere from `start` (default `uav.start`) to `target` (a
/// valid target location): a dict as `scenario_routes` gives, or None when none leads there.
///
/// >>> import ubnav
/// >>> route = ubnav._core.geodesic_route(ubnav.Scenario.builtin("paper-five-obstacles"), [5.0, 6.0, 0.15])
/// >>> round(route["straight"], 2), route["length"] > route["straight"] + 0.3  # round the pillar
/// (5.81, True)
#[pyfunction]
#[pyo3(signature = (scenario, target, start = None))]
pub fn geodesic_route<'py>(py: Python<'py>, scenario: &PyScenario, target: [f64; 3], start: Option<[f64; 3]>) -> PyResult<Bound<'py, PyAny>> {
    let from = start.unwrap_or(scenario.inner.uav.start);
    let route = py.detach(|| ubnav_core::models::uav::geodesic::route(&scenario.inner, target, from)).map_err(scenario_error)?;
    let json = serde_json::to_string(&route).expect("routes serialise");
    py.import("json")?.call_method1("loads", (json,))
}
