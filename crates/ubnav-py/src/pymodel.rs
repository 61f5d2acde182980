//! Models written in Python, adapted to the core's `Pomdp` trait: the slower path that every
//! generic core component (belief updates, solvers) accepts too.
//!
//! A Python model is any object with `num_actions`, `discount`, `reward_range`,
//! `initial_state(rng)` and `step(state, action, rng) -> (state, observation, reward, terminal)`;
//! optionally `legal_actions(state)`, `preferred_actions(state)`,
//! `observation_probability(next_state, action, observation)`, `heuristic_value(state)` and
//! `action_name(action)`. Observations must be hashable. Exceptions raised by these methods
//! become `ModelError`s naming the method.

use std::hash::{Hash, Hasher};

use pyo3::prelude::*;
use ubnav_core::rng::Rng;
use ubnav_core::{ActionId, ModelError, Pomdp, Step};

use crate::rng::PyRng;

/// A Python object held by the core (a state or an observation).
pub struct PyObj(pub Py<PyAny>);

impl Clone for PyObj {
    fn clone(&self) -> Self {
        Python::attach(|py| PyObj(self.0.clone_ref(py)))
    }
}

/// A Python observation with its hash computed once, compared with Python's `==`.
pub struct PyObservation {
    pub obj: Py<PyAny>,
    hash: isize,
}

impl Clone for PyObservation {
    fn clone(&self) -> Self {
        Python::attach(|py| PyObservation { obj: self.obj.clone_ref(py), hash: self.hash })
    }
}

impl PartialEq for PyObservation {
    fn eq(&self, other: &Self) -> bool {
        self.hash == other.hash && Python::attach(|py| self.obj.bind(py).eq(other.obj.bind(py)).unwrap_or(false))
    }
}

impl Eq for PyObservation {}

impl Hash for PyObservation {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.hash.hash(state);
    }
}

impl PyObservation {
    pub fn new(obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self { hash: obj.hash()?, obj: obj.clone().unbind() })
    }
}

/// Which optional methods the Python model has.
struct Hooks {
    legal_actions: bool,
    tree_actions: bool,
    preferred_actions: bool,
    observation_probability: bool,
    heuristic_value: bool,
    action_name: bool,
}

pub struct PythonModel {
    obj: Py<PyAny>,
    num_actions: usize,
    discount: f64,
    reward_range: (f64, f64),
    hooks: Hooks,
}

fn attribute_error(name: &str, problem: &str) -> PyErr {
    pyo3::exceptions::PyTypeError::new_err(format!("Python model: `{name}` {problem}"))
}

impl PythonModel {
    /// Reads and checks the model's constants and methods once.
    pub fn new(obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        let num_actions: usize = obj.getattr("num_actions").and_then(|v| v.extract()).map_err(|_| attribute_error("num_actions", "must be a non-negative integer attribute"))?;
        if num_actions == 0 {
            return Err(attribute_error("num_actions", "must be at least 1"));
        }
        let discount: f64 = obj.getattr("discount").and_then(|v| v.extract()).map_err(|_| attribute_error("discount", "must be a float attribute"))?;
        if !(discount > 0.0 && discount <= 1.0) {
            return Err(attribute_error("discount", &format!("must be in (0, 1], got {discount}")));
        }
        let reward_range: (f64, f64) = obj.getattr("reward_range").and_then(|v| v.extract()).map_err(|_| attribute_error("reward_range", "must be a (min, max) pair of floats"))?;
        if !(reward_range.0.is_finite() && reward_range.1.is_finite() && reward_range.0 <= reward_range.1) {
            return Err(attribute_error("reward_range", &format!("must be finite with min <= max, got {reward_range:?}")));
        }
        for required in ["initial_state", "step"] {
            if !has_method(obj, required) {
                return Err(attribute_error(required, "must be a method"));
            }
        }
        let hooks = Hooks {
            legal_actions: has_method(obj, "legal_actions"),
            tree_actions: has_method(obj, "tree_actions"),
            preferred_actions: has_method(obj, "preferred_actions"),
            observation_probability: has_method(obj, "observation_probability"),
            heuristic_value: has_method(obj, "heuristic_value"),
            action_name: has_method(obj, "action_name"),
        };
        Ok(Self { obj: obj.clone().unbind(), num_actions, discount, reward_range, hooks })
    }

    /// Calls `method` with an `Rng` that continues the core's stream, which goes on from where
    /// the Python draws left it: the model draws as it would if Python called it with that
    /// generator (so a Python loop stepping the model with `Rng.world(seed)` is the core's
    /// episode of `seed`).
    fn call_with_rng<T>(&self, callback: &'static str, rng: &mut Rng, args: impl FnOnce(Python<'_>, Py<PyRng>) -> PyResult<Bound<'_, PyAny>>, convert: impl FnOnce(&Bound<'_, PyAny>) -> PyResult<T>) -> Result<T, ModelError> {
        Python::attach(|py| {
            let prng = Py::new(py, PyRng::from_rng(rng.clone()))?;
            let out = convert(&args(py, prng.clone_ref(py))?);
            *rng = prng.get().snapshot();
            out
        })
        .map_err(|e| callback_error(callback, e))
    }

    fn call<T>(&self, callback: &'static str, call: impl FnOnce(Python<'_>) -> PyResult<T>) -> Result<T, ModelError> {
        Python::attach(call).map_err(|e| callback_error(callback, e))
    }

    fn actions_from(&self, callback: &'static str, state: &PyObj, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        let actions: Vec<ActionId> = self.call(callback, |py| self.obj.call_method1(py, callback, (state.0.clone_ref(py),))?.extract(py))?;
        if let Some(bad) = actions.iter().find(|a| **a >= self.num_actions) {
            return Err(ModelError::Callback { callback, message: format!("returned action {bad}, but the model has {} actions", self.num_actions) });
        }
        out.clear();
        out.extend(actions);
        Ok(())
    }
}

fn has_method(obj: &Bound<'_, PyAny>, name: &str) -> bool {
    obj.getattr(name).is_ok_and(|m| m.is_callable())
}

fn callback_error(callback: &'static str, e: PyErr) -> ModelError {
    ModelError::Callback { callback, message: e.to_string() }
}

impl Pomdp for PythonModel {
    type State = PyObj;
    type Observation = PyObservation;

    fn num_actions(&self) -> usize {
        self.num_actions
    }

    fn action_name(&self, action: ActionId) -> String {
        if !self.hooks.action_name {
            return format!("a{action}");
        }
        self.call("action_name", |py| self.obj.call_method1(py, "action_name", (action,))?.extract::<String>(py)).unwrap_or_else(|_| format!("a{action}"))
    }

    fn discount(&self) -> f64 {
        self.discount
    }

    fn reward_range(&self) -> (f64, f64) {
        self.reward_range
    }

    fn sample_initial_state(&self, rng: &mut Rng) -> Result<PyObj, ModelError> {
        self.call_with_rng("initial_state", rng, |py, prng| self.obj.bind(py).call_method1("initial_state", (prng,)), |v| Ok(PyObj(v.clone().unbind())))
    }

    fn step(&self, state: &PyObj, action: ActionId, rng: &mut Rng) -> Result<Step<PyObj, PyObservation>, ModelError> {
        self.check_action(action)?;
        self.call_with_rng(
            "step",
            rng,
            |py, prng| self.obj.bind(py).call_method1("step", (state.0.clone_ref(py), action, prng)),
            |v| {
                let (s, o, reward, terminal): (Bound<'_, PyAny>, Bound<'_, PyAny>, f64, bool) = v.extract()?;
                Ok(Step { state: PyObj(s.unbind()), observation: PyObservation::new(&o)?, reward, terminal })
            },
        )
    }

    fn legal_actions(&self, state: &PyObj, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        if self.hooks.legal_actions {
            return self.actions_from("legal_actions", state, out);
        }
        out.clear();
        out.extend(0..self.num_actions);
        Ok(())
    }

    fn tree_actions(&self, state: &PyObj, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        if self.hooks.tree_actions {
            return self.actions_from("tree_actions", state, out);
        }
        self.legal_actions(state, out)
    }

    fn preferred_actions(&self, state: &PyObj, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        if self.hooks.preferred_actions {
            return self.actions_from("preferred_actions", state, out);
        }
        out.clear();
        Ok(())
    }

    fn observation_probability(&self, next: &PyObj, action: ActionId, observation: &PyObservation) -> Result<Option<f64>, ModelError> {
        if !self.hooks.observation_probability {
            return Ok(None);
        }
        self.call("observation_probability", |py| self.obj.call_method1(py, "observation_probability", (next.0.clone_ref(py), action, observation.obj.clone_ref(py)))?.extract::<f64>(py)).map(Some)
    }

    fn heuristic_value(&self, state: &PyObj) -> Result<Option<f64>, ModelError> {
        if !self.hooks.heuristic_value {
            return Ok(None);
        }
        self.call("heuristic_value", |py| self.obj.call_method1(py, "heuristic_value", (state.0.clone_ref(py),))?.extract::<f64>(py)).map(Some)
    }
}
