//! Mission observers written in Python: a callable `observer(kind, payload_json)` called at
//! take-off (`started`), at each 10 Hz `sample`, at `step_started` and `step_ended`, for each
//! `event`, after each environment change (`world_changed`, the scenario as changed so far),
//! and when the mission is `finished` (the full record). The GIL is held only for the
//! call. An exception detaches the observer and is recorded in the mission as an
//! `observer_error` event; Ctrl-C (KeyboardInterrupt, and any other non-`Exception`) aborts the
//! mission (it lands and ends as `aborted`, its record and log complete) and is raised after it
//! only if the mission gave no record.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use serde::Serialize;
use ubnav_core::runtime::{EventAt, MissionObserver, MissionRecord, MissionStart, ObserverError, Sample, StepEnded, StepStarted, WorldChanged};

pub struct PyObserver {
    callback: Py<PyAny>,
    interrupt: Option<PyErr>,
    abort: Arc<AtomicBool>,
}

impl PyObserver {
    /// An interruption in `callback` sets `abort`.
    pub fn new(callback: Py<PyAny>, abort: Arc<AtomicBool>) -> Self {
        Self { callback, interrupt: None, abort }
    }

    /// The interruption the callback saw, to raise after the mission.
    pub fn into_interrupt(self) -> Option<PyErr> {
        self.interrupt
    }

    fn call(&mut self, kind: &str, payload: &impl Serialize) -> Result<(), ObserverError> {
        let text = serde_json::to_string(payload).map_err(|e| ObserverError(e.to_string()))?;
        Python::attach(|py| match self.callback.call1(py, (kind, text)) {
            Ok(_) => Ok(()),
            Err(e) if !e.is_instance_of::<PyException>(py) => {
                self.abort.store(true, Ordering::Relaxed);
                self.interrupt.get_or_insert(e);
                Ok(())
            }
            Err(e) => Err(ObserverError(format!("the Python observer raised on `{kind}`: {e}"))),
        })
    }
}

impl MissionObserver for PyObserver {
    fn started(&mut self, start: &MissionStart<'_>) -> Result<(), ObserverError> {
        self.call("started", start)
    }
    fn sample(&mut self, sample: &Sample) -> Result<(), ObserverError> {
        self.call("sample", sample)
    }
    fn step_started(&mut self, step: &StepStarted<'_>) -> Result<(), ObserverError> {
        self.call("step_started", step)
    }
    fn step_ended(&mut self, step: &StepEnded<'_>) -> Result<(), ObserverError> {
        self.call("step_ended", step)
    }
    fn event(&mut self, event: &EventAt<'_>) -> Result<(), ObserverError> {
        self.call("event", event)
    }
    fn world_changed(&mut self, world: &WorldChanged<'_>) -> Result<(), ObserverError> {
        self.call("world_changed", world)
    }
    fn finished(&mut self, record: &MissionRecord) -> Result<(), ObserverError> {
        self.call("finished", record)
    }
}
