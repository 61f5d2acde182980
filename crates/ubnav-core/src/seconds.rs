//! Times the user gives in seconds (scenario fields, CLI options, Python arguments) as
//! [`Duration`]s. `Duration::from_secs_f64` panics on values a `Duration` cannot hold (1e300),
//! and an `Instant` plus a huge `Duration` panics too, so every such time is bounded here once.

use std::time::Duration;

/// The longest time accepted from the user, in seconds: one day. Far beyond any planning time,
/// time-out or mission, yet small enough that `Instant::now() + it` cannot overflow.
pub const MAX_SECONDS: f64 = 86_400.0;

/// `seconds` of `field` (a scenario field, option or argument) is not a usable time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} {}", seconds_problem(*.value).unwrap_or_default())]
pub struct SecondsError {
    pub field: String,
    pub value: f64,
}

/// What is wrong with `seconds` as a time (`must be …`), if anything; the caller names the field.
pub fn seconds_problem(seconds: f64) -> Option<String> {
    let usable = seconds > 0.0 && seconds <= MAX_SECONDS && Duration::try_from_secs_f64(seconds).is_ok();
    (!usable).then(|| format!("must be a positive number of seconds, at most {MAX_SECONDS} (one day), got {seconds:?}"))
}

/// `seconds` as a `Duration`, or an error naming `field` when it is not positive, finite and at
/// most [`MAX_SECONDS`].
pub fn duration(field: &str, seconds: f64) -> Result<Duration, SecondsError> {
    match seconds_problem(seconds) {
        None => Ok(Duration::from_secs_f64(seconds)),
        Some(_) => Err(SecondsError { field: field.to_owned(), value: seconds }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_beyond_a_day_or_not_positive_are_errors_naming_the_field() {
        assert_eq!(duration("planning_time", 0.5), Ok(Duration::from_millis(500)));
        assert_eq!(duration("planning_time", MAX_SECONDS), Ok(Duration::from_secs(86_400)));
        for bad in [1e300, f64::INFINITY, f64::NAN, 0.0, -1.0, MAX_SECONDS * 1.01] {
            let e = duration("planning_time", bad).unwrap_err();
            assert_eq!(e.field, "planning_time");
            assert!(e.to_string().contains("at most 86400"), "{e}");
        }
    }
}
