//! The UAV navigation model from Python. Angles are radians, as in the core.

use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use ubnav_core::models::uav::{Event, Odometry, UavModel, UavObservation, UavState};
use ubnav_core::{Pomdp, geometry::Vec3};

use crate::args::{int, ints, opt_int, point};
use crate::errors::{model_error, scenario_error};
use crate::rng::PyRng;
use crate::scenario::PyScenario;

pub type Triple = (f64, f64, f64);

pub fn triple(v: Vec3) -> Triple {
    (v[0], v[1], v[2])
}

pub fn vec3(t: Triple) -> Vec3 {
    [t.0, t.1, t.2]
}

/// The paper's navigation and target-finding POMDP for one scenario and target belief: the
/// target prior is centred on location number `target` of the scenario, or on a point (a
/// tuple or a numpy array).
///
/// >>> import numpy as np, ubnav
/// >>> model = ubnav.UavModel(ubnav.load_scenario("paper-five-obstacles"), np.array([5.0, 6.0, 0.15]))
/// >>> rng = ubnav.Rng(1)
/// >>> state = model.sample_initial_state(rng)
/// >>> state, observation, reward, terminal = model.step(state, model.action_names.index("forward"), rng)
/// >>> reward < 0, terminal
/// (True, False)
#[pyclass(name = "UavModel", module = "ubnav._core", frozen)]
pub struct PyUavModel {
    pub inner: Arc<UavModel>,
}

/// A state: UAV position (m), heading (rad), body velocities (m/s), target position (m) and,
/// under the drift odometry model, the dead reckoning's error (m, estimate minus truth, world
/// x–y), the optical flow's velocity bias (m/s, body forward and left) and heading bias (rad),
/// and the seconds since take-off or the last AR-tag fix.
///
/// >>> import numpy as np, ubnav
/// >>> s = ubnav.UavState(np.array([1.0, 2.0, 0.7]), 0.0, (5.0, 6.0, 0.15))
/// >>> s.position
/// (1.0, 2.0, 0.7)
#[pyclass(name = "UavState", module = "ubnav._core")]
#[derive(Clone)]
pub struct PyUavState {
    #[pyo3(get)]
    pub position: Triple,
    #[pyo3(get, set)]
    pub heading: f64,
    #[pyo3(get, set)]
    pub forward_velocity: f64,
    #[pyo3(get, set)]
    pub lateral_velocity: f64,
    #[pyo3(get)]
    pub target: Triple,
    #[pyo3(get, set)]
    pub odometry_error: (f64, f64),
    #[pyo3(get, set)]
    pub velocity_bias: (f64, f64),
    #[pyo3(get, set)]
    pub heading_bias: f64,
    #[pyo3(get, set)]
    pub since_fix: f64,
    #[pyo3(get, set)]
    pub fixed_at: (f64, f64),
}

impl From<UavState> for PyUavState {
    fn from(s: UavState) -> Self {
        let o = s.odometry;
        Self {
            position: triple(s.position),
            heading: s.heading,
            forward_velocity: s.forward_velocity,
            lateral_velocity: s.lateral_velocity,
            target: triple(s.target),
            odometry_error: (o.error[0], o.error[1]),
            velocity_bias: (o.velocity_bias[0], o.velocity_bias[1]),
            heading_bias: f64::from(o.heading_bias),
            since_fix: f64::from(o.since_fix),
            fixed_at: (o.fixed_at[0], o.fixed_at[1]),
        }
    }
}

impl From<&PyUavState> for UavState {
    fn from(s: &PyUavState) -> Self {
        let odometry = Odometry { error: [s.odometry_error.0, s.odometry_error.1], velocity_bias: [s.velocity_bias.0, s.velocity_bias.1], heading_bias: s.heading_bias as f32, since_fix: s.since_fix as f32, fixed_at: [s.fixed_at.0, s.fixed_at.1] };
        UavState { position: vec3(s.position), heading: s.heading, forward_velocity: s.forward_velocity, lateral_velocity: s.lateral_velocity, target: vec3(s.target), odometry }
    }
}

#[pymethods]
impl PyUavState {
    #[new]
    #[pyo3(signature = (position, heading, target, forward_velocity = 0.0, lateral_velocity = 0.0, odometry_error = (0.0, 0.0), velocity_bias = (0.0, 0.0), heading_bias = 0.0, since_fix = 0.0, fixed_at = (0.0, 0.0)))]
    #[allow(clippy::too_many_arguments)]
    fn new(position: &Bound<'_, PyAny>, heading: f64, target: &Bound<'_, PyAny>, forward_velocity: f64, lateral_velocity: f64, odometry_error: (f64, f64), velocity_bias: (f64, f64), heading_bias: f64, since_fix: f64, fixed_at: (f64, f64)) -> PyResult<Self> {
        Ok(Self { position: point("position", position)?, heading, forward_velocity, lateral_velocity, target: point("target", target)?, odometry_error, velocity_bias, heading_bias, since_fix, fixed_at })
    }

    #[setter]
    fn set_position(&mut self, position: &Bound<'_, PyAny>) -> PyResult<()> {
        self.position = point("position", position)?;
        Ok(())
    }

    #[setter]
    fn set_target(&mut self, target: &Bound<'_, PyAny>) -> PyResult<()> {
        self.target = point("target", target)?;
        Ok(())
    }

    fn __repr__(&self) -> String {
        format!(
            "UavState(position={:?}, heading={}, forward_velocity={}, lateral_velocity={}, target={:?}, odometry_error={:?}, velocity_bias={:?}, heading_bias={}, since_fix={}, fixed_at={:?})",
            self.position, self.heading, self.forward_velocity, self.lateral_velocity, self.target, self.odometry_error, self.velocity_bias, self.heading_bias, self.since_fix, self.fixed_at
        )
    }

    fn __eq__(&self, other: &Self) -> bool {
        UavState::from(self) == UavState::from(other)
    }
}

/// A discrete observation: the observed position's cell, the AR tag read (if any) and the
/// target's [column, row] in the downward image (if in view).
///
/// >>> import ubnav
/// >>> ubnav.UavObservation((3, 1, 2), tag=None, target=(1, 1)) == ubnav.UavObservation((3, 1, 2), None, (1, 1))
/// True
#[pyclass(name = "UavObservation", module = "ubnav._core", frozen, get_all)]
#[derive(Clone)]
pub struct PyUavObservation {
    pub cell: (i32, i32, i32),
    pub tag: Option<u32>,
    pub target: Option<(u16, u16)>,
}

impl From<UavObservation> for PyUavObservation {
    fn from(o: UavObservation) -> Self {
        Self { cell: (o.cell[0], o.cell[1], o.cell[2]), tag: o.tag, target: o.target.map(|t| (t[0], t[1])) }
    }
}

impl From<&PyUavObservation> for UavObservation {
    fn from(o: &PyUavObservation) -> Self {
        UavObservation { cell: [o.cell.0, o.cell.1, o.cell.2], tag: o.tag, target: o.target.map(|t| [t.0, t.1]) }
    }
}

#[pymethods]
impl PyUavObservation {
    #[new]
    #[pyo3(signature = (cell, tag = None, target = None))]
    fn new(cell: &Bound<'_, PyAny>, tag: Option<&Bound<'_, PyAny>>, target: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let [x, y, z] = ints::<i32, 3>("cell", cell)?;
        let target = target.filter(|t| !t.is_none()).map(|t| ints::<u16, 2>("target", t)).transpose()?;
        Ok(Self { cell: (x, y, z), tag: opt_int("tag", tag)?, target: target.map(|[c, r]| (c, r)) })
    }

    fn __eq__(&self, other: &Self) -> bool {
        UavObservation::from(self) == UavObservation::from(other)
    }

    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        UavObservation::from(self).hash(&mut h);
        h.finish()
    }

    fn __repr__(&self) -> String {
        format!("UavObservation(cell={:?}, tag={:?}, target={:?})", self.cell, self.tag, self.target)
    }
}

#[pymethods]
impl PyUavModel {
    /// The model for `scenario` with the target prior centred on location number `target` of
    /// the scenario, or on the given (x, y, z).
    #[new]
    #[pyo3(signature = (scenario, target = None))]
    fn new(scenario: &PyScenario, target: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let model = match target {
            None => UavModel::new(&scenario.inner, 0),
            Some(t) if t.is_instance_of::<pyo3::types::PyInt>() => UavModel::new(&scenario.inner, int("target", t)?),
            Some(t) => UavModel::with_target(&scenario.inner, vec3(point("target", t)?)),
        }
        .map_err(scenario_error)?;
        Ok(Self { inner: Arc::new(model) })
    }

    #[getter]
    fn num_actions(&self) -> usize {
        self.inner.num_actions()
    }

    #[getter]
    fn action_names(&self) -> Vec<String> {
        (0..self.inner.num_actions()).map(|a| self.inner.action_name(a)).collect()
    }

    #[getter]
    fn discount(&self) -> f64 {
        self.inner.discount()
    }

    #[getter]
    fn reward_range(&self) -> (f64, f64) {
        self.inner.reward_range()
    }

    #[getter]
    fn target_mean(&self) -> Triple {
        triple(self.inner.target_mean())
    }

    /// The model's summary as a dict.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let json = serde_json::to_string(&self.inner.summary()).expect("summaries serialise");
        py.import("json")?.call_method1("loads", (json,))
    }

    /// A state drawn from the initial belief (Equation (1)).
    fn sample_initial_state(&self, rng: &PyRng) -> PyResult<PyUavState> {
        rng.with(|r| self.inner.sample_initial_state(r)).map(Into::into).map_err(model_error)
    }

    /// One generative step: (next_state, observation, reward, terminal).
    fn step(&self, state: PyRef<'_, PyUavState>, action: &Bound<'_, PyAny>, rng: &PyRng) -> PyResult<(PyUavState, PyUavObservation, f64, bool)> {
        let action: usize = int("action", action)?;
        let step = rng.with(|r| self.inner.step(&UavState::from(&*state), action, r)).map_err(model_error)?;
        Ok((step.state.into(), step.observation.into(), step.reward, step.terminal))
    }

    /// The noiseless transition with heading deviation `deviation` (rad): (next_state, event)
    /// with event one of "none", "collision", "out_of_region".
    #[pyo3(signature = (state, action, deviation = 0.0))]
    fn fly(&self, state: PyRef<'_, PyUavState>, action: &Bound<'_, PyAny>, deviation: f64) -> PyResult<(PyUavState, &'static str)> {
        let action: usize = int("action", action)?;
        self.inner.check_action(action).map_err(model_error)?;
        let (next, event) = self.inner.fly(&UavState::from(&*state), action, deviation);
        let name = match event {
            Event::None => "none",
            Event::Collision => "collision",
            Event::OutOfRegion => "out_of_region",
        };
        Ok((next.into(), name))
    }

    /// p(o | s', a) under the paper's independent-error model; None under the drift model,
    /// whose observation depends on the state the action started from too.
    fn observation_probability(&self, next_state: PyRef<'_, PyUavState>, action: &Bound<'_, PyAny>, observation: PyRef<'_, PyUavObservation>) -> PyResult<Option<f64>> {
        let action: usize = int("action", action)?;
        self.inner.observation_probability(&UavState::from(&*next_state), action, &UavObservation::from(&*observation)).map_err(model_error)
    }

    /// The downward camera footprint: dict with center, forward, width, height and corners.
    fn footprint<'py>(&self, py: Python<'py>, state: PyRef<'_, PyUavState>) -> PyResult<Bound<'py, PyDict>> {
        let fp = self.inner.footprint(&UavState::from(&*state));
        let d = PyDict::new(py);
        d.set_item("center", (fp.center[0], fp.center[1]))?;
        d.set_item("forward", (fp.forward[0], fp.forward[1]))?;
        d.set_item("width", 2.0 * fp.half_width)?;
        d.set_item("height", 2.0 * fp.half_height)?;
        d.set_item("corners", fp.corners().map(|c| (c[0], c[1])).to_vec())?;
        Ok(d)
    }

    /// The target's (column, row) in the downward image, or None when out of view.
    fn target_image_cell(&self, state: PyRef<'_, PyUavState>) -> Option<(u16, u16)> {
        self.inner.target_image_cell(&UavState::from(&*state)).map(|c| (c[0], c[1]))
    }

    /// The id of the AR tag the front camera reads, or None.
    fn visible_tag(&self, state: PyRef<'_, PyUavState>) -> Option<u32> {
        self.inner.visible_tag(&UavState::from(&*state))
    }

    /// Whether a UAV centred at `position` touches an obstacle.
    fn collides(&self, position: &Bound<'_, PyAny>) -> PyResult<bool> {
        Ok(self.inner.collides(vec3(point("position", position)?)))
    }

    /// The world position of AR tag `id`'s centre, or None.
    fn tag_center(&self, id: &Bound<'_, PyAny>) -> PyResult<Option<Triple>> {
        Ok(self.inner.tag_center(int("id", id)?).map(triple))
    }

    /// The downward image's cell `(column, row)` of a detection at camera angles
    /// `(angle_x, angle_y)` (rad from the image centre, towards the body's right and back);
    /// None outside the image.
    fn image_cell_of_angles(&self, angles: (f64, f64)) -> Option<(u16, u16)> {
        self.inner.image_cell_of_angles([angles.0, angles.1]).map(|c| (c[0], c[1]))
    }

    /// The camera angles (angle_x towards the body's right, angle_y towards its back, rad) of
    /// the centre of image cell (column, row): how a `LANDING_TARGET` reports a detection.
    fn image_cell_angles(&self, cell: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let [x, y] = self.inner.image_cell_angles(ints("cell", cell)?).map_err(pyo3::exceptions::PyValueError::new_err)?;
        Ok((x, y))
    }

    fn __repr__(&self) -> String {
        format!("UavModel({:?}, target={:?})", self.inner.name(), self.inner.target_mean())
    }
}
