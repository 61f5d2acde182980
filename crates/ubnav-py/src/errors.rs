//! The one place where core errors become Python exceptions, keeping the core's message.

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use ubnav_core::{ModelError as CoreModelError, ScenarioError as CoreScenarioError};

// Named as users import them: `ubnav.ScenarioError`.
create_exception!(ubnav, ScenarioError, PyValueError, "A scenario file or text is invalid; the message names the source, the field and the problem.");
create_exception!(ubnav, VehicleError, PyRuntimeError, "A vehicle could not be flown: a bad connection string, no heartbeat, a denied command, a failed take-off.");
create_exception!(ubnav, ModelError, PyRuntimeError, "A model could not answer: invalid action, a failing Python callback, or an empty belief.");

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("ModelError", m.py().get_type::<ModelError>())?;
    m.add("VehicleError", m.py().get_type::<VehicleError>())?;
    Ok(())
}

pub fn scenario_error(e: CoreScenarioError) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

pub fn model_error(e: CoreModelError) -> PyErr {
    ModelError::new_err(e.to_string())
}
