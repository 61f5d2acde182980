//! The core's seeded generator, for Python-defined models and seeded calls from Python.

use std::sync::Mutex;

use pyo3::prelude::*;
use ubnav_core::rng::{self, Rng};

use crate::args::int;

/// A seeded random-number generator (Xoshiro256++). The same seed gives the same stream.
///
/// >>> import ubnav
/// >>> a, b = ubnav.Rng(7), ubnav.Rng(7)
/// >>> a.uniform() == b.uniform(), 0 <= a.integer(10) < 10
/// (True, True)
#[pyclass(name = "Rng", module = "ubnav._core", frozen)]
pub struct PyRng {
    inner: Mutex<Rng>,
}

impl PyRng {
    pub fn from_seed(seed: u64) -> Self {
        Self::from_rng(rng::seeded(seed))
    }

    /// A generator continuing `rng`'s stream.
    pub fn from_rng(rng: Rng) -> Self {
        Self { inner: Mutex::new(rng) }
    }

    /// Where the stream is now (to continue it elsewhere).
    pub fn snapshot(&self) -> Rng {
        self.with(|r| r.clone())
    }

    /// Runs `f` with exclusive access to the generator.
    pub fn with<T>(&self, f: impl FnOnce(&mut Rng) -> T) -> T {
        let mut guard = self.inner.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        f(&mut guard)
    }
}

#[pymethods]
impl PyRng {
    #[new]
    fn new(seed: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self::from_seed(int("seed", seed)?))
    }

    /// The generator of the simulated world in `run_episode(model, seed=seed)`: a loop that
    /// steps the model with it and plans with `Planner(model, seed=seed)` repeats that episode.
    #[staticmethod]
    fn world(seed: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self::from_seed(ubnav_core::evaluation::world_seed(int("seed", seed)?)))
    }

    /// A uniform deviate in [0, 1).
    fn uniform(&self) -> f64 {
        self.with(rng::uniform)
    }

    /// A normal deviate N(mean, sd²).
    #[pyo3(signature = (mean = 0.0, sd = 1.0))]
    fn normal(&self, mean: f64, sd: f64) -> PyResult<f64> {
        if let Some(problem) = rng::normal_problem(mean, sd) {
            return Err(pyo3::exceptions::PyValueError::new_err(problem));
        }
        Ok(mean + sd * self.with(rng::standard_normal))
    }

    /// A uniform integer in 0..n (n > 0).
    fn integer(&self, n: &Bound<'_, PyAny>) -> PyResult<usize> {
        let n: usize = int("n", n)?;
        if n == 0 {
            return Err(pyo3::exceptions::PyValueError::new_err("integer(n) needs n > 0"));
        }
        Ok(self.with(|r| rng::index(r, n)))
    }

    /// A 64-bit seed for a derived generator.
    fn seed(&self) -> u64 {
        self.with(rng::next_u64)
    }
}
