//! Cameras written in Python (`ubnav.perception`): an object with `rate` (frames/s) and
//! `frame(time, truth, readings)`, where `truth` is `(x, y, z, heading)` or None and `readings`
//! a dict of the driver's sensor values; it returns `(tag_fix, target_cell)`, each None or
//! `(tag_id, (x, y, z), pose)` and `(column, row)`, the fix's `pose` None or `(heading,
//! position_sd, heading_sd)` (rad, m, rad; see the core's `FixPose`). The GIL is held only for the call; an exception
//! ends the mission as a driver failure naming the camera, Ctrl-C aborts it (it lands).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use ubnav_core::vehicle::camera::{Camera, Detections};
use ubnav_core::vehicle::{DriverError, FixPose, SensorReadings, TagFix, TruePose};

type Seen = (Option<(u32, (f64, f64, f64), Option<(f64, f64, f64)>)>, Option<(u16, u16)>);

pub struct PyCamera {
    camera: Py<PyAny>,
    abort: Arc<AtomicBool>,
}

impl PyCamera {
    /// The camera and its frame rate, checked like the scenario's.
    pub fn new(py: Python<'_>, camera: Py<PyAny>, abort: Arc<AtomicBool>) -> PyResult<(Self, f64)> {
        let rate: f64 = camera.getattr(py, "rate")?.extract(py)?;
        if !(rate.is_finite() && rate > 0.0 && rate <= ubnav_core::scenario::MAX_RATE) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!("camera.rate must be in (0, {}] frames/s, got {rate}", ubnav_core::scenario::MAX_RATE)));
        }
        Ok((Self { camera, abort }, rate))
    }
}

fn readings_dict<'py>(py: Python<'py>, r: &SensorReadings) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("forward_velocity", r.forward_velocity)?;
    d.set_item("lateral_velocity", r.lateral_velocity)?;
    d.set_item("heading", r.heading)?;
    d.set_item("altitude", r.altitude)?;
    Ok(d)
}

impl Camera for PyCamera {
    fn frame(&mut self, time: f64, truth: Option<TruePose>, readings: &SensorReadings) -> Result<Detections, DriverError> {
        let truth = truth.map(|p| (p.position[0], p.position[1], p.position[2], p.heading));
        Python::attach(|py| {
            let answer = readings_dict(py, readings).and_then(|r| self.camera.call_method1(py, "frame", (time, truth, r))).and_then(|a| a.extract::<Seen>(py).map_err(PyErr::from));
            match answer {
                Ok((tag, target)) => {
                    let tag_fix = tag.map(|(id, (x, y, z), pose)| TagFix { tag: id, position: [x, y, z], pose: pose.map(|(heading, position_sd, heading_sd)| FixPose { heading, position_sd, heading_sd }) });
                    if let Some(problem) = tag_fix.and_then(|f| f.pose).and_then(|p| p.problem()) {
                        return Err(DriverError::Failed(format!("the camera's tag fix at t = {time:.2} s: {problem}")));
                    }
                    Ok(Detections { tag_fix, target_in_image: target.map(|(c, r)| [c, r]) })
                }
                Err(e) if !e.is_instance_of::<PyException>(py) => {
                    self.abort.store(true, Ordering::Relaxed);
                    Ok(Detections::default())
                }
                Err(e) => Err(DriverError::Failed(format!("the camera failed at t = {time:.2} s: {e}"))),
            }
        })
    }
}
