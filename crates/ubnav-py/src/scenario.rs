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
