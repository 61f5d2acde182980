//! The one dispatch from a Python argument to a core model: a core model object, or any Python
//! object implementing the model protocol (the slower path). Generic core components are
//! instantiated once per kind here.

use std::sync::Arc;

use pyo3::prelude::*;
use ubnav_core::models::uav::UavModel;

use crate::pymodel::PythonModel;
use crate::uav::PyUavModel;

pub enum AnyModel {
    Uav(Arc<UavModel>),
    Python(Arc<PythonModel>),
}

impl AnyModel {
    pub fn from_py(obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(m) = obj.cast::<PyUavModel>() {
            return Ok(AnyModel::Uav(m.get().inner.clone()));
        }
        Ok(AnyModel::Python(Arc::new(PythonModel::new(obj)?)))
    }
}
