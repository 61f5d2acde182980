//! Particle beliefs from Python, for core and Python-defined models alike.

use pyo3::prelude::*;
use ubnav_core::belief::{ParticleBelief, UpdateStats};
use ubnav_core::models::uav::UavState;

use crate::args::{int, opt_int};
use crate::errors::model_error;
use crate::models::AnyModel;
use crate::pymodel::{PyObj, PyObservation};
use crate::rng::PyRng;
use crate::uav::{PyUavObservation, PyUavState};

enum Particles {
    Uav(ParticleBelief<UavState>),
    Python(ParticleBelief<PyObj>),
}

/// An unweighted particle belief tied to its model.
///
/// >>> import ubnav
/// >>> model = ubnav.UavModel(ubnav.load_scenario("paper-five-obstacles"), 3)
/// >>> b = ubnav.ParticleBelief.initial(model, 200, ubnav.Rng(0))
/// >>> b.array().shape
/// (200, 9)
#[pyclass(name = "ParticleBelief", module = "ubnav._core", frozen)]
pub struct PyParticleBelief {
    model: AnyModel,
    particles: Particles,
}

#[pymethods]
impl PyParticleBelief {
    /// `n` samples of the model's initial belief.
    #[staticmethod]
    fn initial(model: &Bound<'_, PyAny>, n: &Bound<'_, PyAny>, rng: &PyRng) -> PyResult<Self> {
        let n: usize = int("n", n)?;
        // An empty belief cannot be updated or planned from.
        if let Some(problem) = ubnav_core::belief::particle_count_problem(n) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!("n {problem}")));
        }
        let model = AnyModel::from_py(model)?;
        let particles = match &model {
            AnyModel::Uav(m) => rng.with(|r| ParticleBelief::initial(m.as_ref(), n, r)).map(Particles::Uav),
            AnyModel::Python(m) => rng.with(|r| ParticleBelief::initial(m.as_ref(), n, r)).map(Particles::Python),
            AnyModel::Benchmark(_) => {
                return Err(pyo3::exceptions::PyTypeError::new_err("ParticleBelief takes a UavModel or a Python-defined model; benchmark problems run through run_episode"));
            }
        }
        .map_err(model_error)?;
        Ok(Self { model, particles })
    }

    /// The belief after `action` and `observation`: method "rejection" (exact, any model) or
    /// "importance" (needs the model's observation_probability). Returns (belief, stats) with
    /// stats = {"attempts", "accepted"}. Raises ModelError when no particle is consistent.
    #[pyo3(signature = (action, observation, rng, n = None, method = "rejection", max_attempts = None))]
    fn update(&self, py: Python<'_>, action: &Bound<'_, PyAny>, observation: &Bound<'_, PyAny>, rng: &PyRng, n: Option<&Bound<'_, PyAny>>, method: &str, max_attempts: Option<&Bound<'_, PyAny>>) -> PyResult<(Self, Py<PyAny>)> {
        let action: usize = int("action", action)?;
        let (n, max_attempts): (Option<usize>, Option<usize>) = (opt_int("n", n)?, opt_int("max_attempts", max_attempts)?);
        let target = n.unwrap_or_else(|| self.len());
        let max_attempts = max_attempts.unwrap_or(target.saturating_mul(1000).max(1000));
        let importance = match method {
            "rejection" => false,
            "importance" => true,
            other => return Err(pyo3::exceptions::PyValueError::new_err(format!("method must be \"rejection\" or \"importance\", got {other:?}"))),
        };
        macro_rules! update {
            ($belief:expr, $model:expr, $obs:expr, $wrap:path) => {{
                let obs = $obs;
                let result = rng.with(|r| {
                    if importance {
                        $belief.update_by_importance($model, action, &obs, target, r)
                    } else {
                        $belief.update_by_rejection($model, action, &obs, target, max_attempts, r)
                    }
                });
                result.map(|(b, s)| ($wrap(b), s))
            }};
        }
        let (particles, stats) = match (&self.model, &self.particles) {
            (AnyModel::Uav(m), Particles::Uav(b)) => update!(b, m.as_ref(), (&*observation.cast::<PyUavObservation>()?.get()).into(), Particles::Uav),
            (AnyModel::Python(m), Particles::Python(b)) => update!(b, m.as_ref(), PyObservation::new(observation)?, Particles::Python),
            _ => unreachable!("a belief's particles always match its model"),
        }
        .map_err(model_error)?;
        Ok((Self { model: self.model.clone(), particles }, stats_dict(py, stats)?))
    }

    /// The particles: UavState objects for the UAV model, the model's own objects otherwise.
    fn particles(&self, py: Python<'_>) -> PyResult<Vec<Py<PyAny>>> {
        match &self.particles {
            Particles::Uav(b) => b.particles().iter().map(|s| Ok(Py::new(py, PyUavState::from(*s))?.into_any())).collect(),
            Particles::Python(b) => Ok(b.particles().iter().map(|s| s.0.clone_ref(py)).collect()),
        }
    }

    /// The particles as a numpy array: `(n, 9)` floats for the UAV model (columns
    /// `UAV_STATE_FIELDS`), else the array numpy makes of the model's states.
    fn array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let np = py.import("numpy")?;
        match &self.particles {
            Particles::Uav(b) => np.call_method1("asarray", (b.particles().iter().map(crate::planner::uav_row).collect::<Vec<_>>(),)),
            Particles::Python(_) => np.call_method1("asarray", (self.particles(py)?,)),
        }
    }

    fn __len__(&self) -> usize {
        self.len()
    }
}

impl PyParticleBelief {
    fn len(&self) -> usize {
        match &self.particles {
            Particles::Uav(b) => b.len(),
            Particles::Python(b) => b.len(),
        }
    }
}

fn stats_dict(py: Python<'_>, s: UpdateStats) -> PyResult<Py<PyAny>> {
    let d = pyo3::types::PyDict::new(py);
    d.set_item("attempts", s.attempts)?;
    d.set_item("accepted", s.accepted)?;
    Ok(d.into_any().unbind())
}
