//! Error types of the core. Every message names what was wrong so that the CLI and the Python
//! binding can show it as it is.

use thiserror::Error;

/// A scenario file (or text) that cannot become a model.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{source_name}: {field}: {problem}")]
pub struct ScenarioError {
    /// The file path, or a description of where the text came from.
    pub source_name: String,
    /// The dotted path of the offending field (`obstacles[2].min`), or `(file)` for the whole file.
    pub field: String,
    pub problem: String,
}

impl ScenarioError {
    pub fn new(source_name: &str, field: impl Into<String>, problem: impl Into<String>) -> Self {
        Self { source_name: source_name.to_owned(), field: field.into(), problem: problem.into() }
    }
}

/// A failure inside a model's generative functions (a model defined outside Rust may raise) or
/// a request the model cannot answer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    #[error("action {action} is out of range: the model has {num_actions} actions")]
    InvalidAction { action: usize, num_actions: usize },
    #[error("model callback `{callback}` failed: {message}")]
    Callback { callback: &'static str, message: String },
    #[error("the belief has no particles: {0}")]
    EmptyBelief(String),
    #[error("the model does not provide an observation likelihood p(o | s', a)")]
    NoObservationLikelihood,
    #[error("cannot sample {what}: {reason}")]
    Sampling { what: &'static str, reason: String },
}
