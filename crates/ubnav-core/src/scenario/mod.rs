//! Scenario files: the declarative description of a mission (flying region, obstacles and their
//! AR tags, start and target beliefs, actions, step responses, noise, cameras, rewards).
//!
//! A scenario file is TOML. It is laid over the built-in defaults (`scenarios/defaults.toml`,
//! which holds every number of the paper) table by table, then deserialised strictly (unknown
//! keys are errors) and validated. Every error names the source, the field and the problem.
//! Angles are degrees in files; models convert them to radians once, at construction.

mod format;
mod perception;
mod validate;

pub use format::*;
pub use perception::*;
pub(crate) use validate::{apply_change, target_location, validate_step_intervals};
pub use validate::{MAX_ACTION_SPEED, MAX_HEADING_DEG, MAX_HEADING_SD_DEG, MAX_RATE};

use crate::error::ScenarioError;

/// The defaults every scenario is laid over.
pub const DEFAULTS_TOML: &str = include_str!("../../../../scenarios/defaults.toml");

/// The scenarios shipped with ubnav, by name.
pub const BUILTIN: &[(&str, &str)] = &[
    ("paper-five-obstacles", include_str!("../../../../scenarios/paper-five-obstacles.toml")),
    ("paper-four-obstacles-tags", include_str!("../../../../scenarios/paper-four-obstacles-tags.toml")),
];

/// The text of a shipped scenario.
pub fn builtin(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, text)| *text)
}

impl Scenario {
    /// Reads and validates a scenario file. The files it names (the cameras' calibrations) are
    /// taken from the scenario file's directory when their paths are relative, and are
    /// absolute in the scenario returned.
    pub fn load(path: &std::path::Path) -> Result<Scenario, ScenarioError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError::new(&source, "(file)", format!("cannot be read: {e}")))?;
        let dir = path.parent().unwrap_or(std::path::Path::new(""));
        Self::parse(&text, &source, Some(dir))
    }

    /// Parses and validates scenario text; `source` names it in error messages. The files it
    /// names are taken from the working directory when their paths are relative.
    pub fn from_toml(text: &str, source: &str) -> Result<Scenario, ScenarioError> {
        Self::parse(text, source, None)
    }

    /// `from_toml` with the relative file paths taken from `dir`.
    fn parse(text: &str, source: &str, dir: Option<&std::path::Path>) -> Result<Scenario, ScenarioError> {
        let user: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| ScenarioError::new(source, "(syntax)", one_line(&e.to_string())))?;
        let mut merged: toml::Table = DEFAULTS_TOML.parse().expect("the built-in defaults are valid TOML");
        overlay(&mut merged, user);
        let value = toml::Value::Table(merged);
        let mut scenario: Scenario = serde_path_to_error::deserialize(value).map_err(|e| {
            let field = e.path().to_string();
            ScenarioError::new(source, if field == "." { "(top level)".into() } else { field }, e.into_inner().to_string())
        })?;
        if let Some(dir) = dir {
            scenario.perception.resolve_files(dir);
        }
        validate::check(&scenario).map_err(|(field, problem)| ScenarioError::new(source, field, problem))?;
        Ok(scenario)
    }

    /// The scenario as TOML, defaults filled in.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a validated scenario serialises")
    }

    /// The scenario as JSON, defaults filled in.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a validated scenario serialises")
    }
}

/// Lays `top` over `base`: tables merge key by key, everything else (lists included) replaces.
fn overlay(base: &mut toml::Table, top: toml::Table) {
    for (key, value) in top {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => overlay(b, t),
            (_, v) => {
                base.insert(key, v);
            }
        }
    }
}

fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests;
