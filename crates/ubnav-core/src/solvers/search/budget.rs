//! The planning budget (time and/or simulations) and the clock that decides, cheaply, when a
//! search has spent it.

use std::time::{Duration, Instant};

use crate::solvers::SolverError;

/// How much a call to `plan` may spend. At least one limit must be set; the search stops at
/// whichever is reached first. A plan always runs at least one simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// Wall-clock planning time.
    pub time: Option<Duration>,
    /// Number of simulations (over all threads: each thread runs its share).
    pub simulations: Option<u64>,
}

impl Budget {
    pub fn time(time: Duration) -> Self {
        Self { time: Some(time), simulations: None }
    }

    pub fn simulations(n: u64) -> Self {
        Self { time: None, simulations: Some(n) }
    }

    pub fn validate(&self) -> Result<(), SolverError> {
        match (self.time, self.simulations) {
            (None, None) => Err(SolverError::InvalidConfig("the budget needs a time or a simulation count".into())),
            (_, Some(0)) => Err(SolverError::InvalidConfig("a simulation budget must be positive".into())),
            _ => Ok(()),
        }
    }

    /// The simulation budget of thread `t` out of `threads`: the count split as evenly as possible.
    pub fn simulations_for_thread(&self, t: usize, threads: usize) -> Option<u64> {
        self.simulations.map(|n| {
            let (threads, t) = (threads as u64, t as u64);
            n / threads + u64::from(t < n % threads)
        })
    }
}

/// How often the clock is read during a timed search (the adaptive check interval aims at this).
const CHECK_PERIOD: Duration = Duration::from_micros(200);
const MAX_CHECK_INTERVAL: u64 = 1 << 14;

/// Decides when a search stops, reading the clock only every `interval` simulations, with
/// `interval` adapted to the measured simulation rate so that the clock is read about every
/// `CHECK_PERIOD` and the search ends within about that much of its deadline.
#[derive(Debug, Clone)]
pub struct BudgetClock {
    start: Instant,
    deadline: Option<Instant>,
    max_simulations: u64,
    next_check: u64,
}

impl BudgetClock {
    /// `simulations`: this thread's share of the simulation budget.
    pub fn new(start: Instant, time: Option<Duration>, simulations: Option<u64>) -> Self {
        Self {
            start,
            deadline: time.map(|t| start + t),
            max_simulations: simulations.unwrap_or(u64::MAX),
            next_check: 1,
        }
    }

    /// Whether the search must stop after `done` simulations.
    #[inline]
    pub fn should_stop(&mut self, done: u64) -> bool {
        if done >= self.max_simulations {
            return true;
        }
        if done < self.next_check {
            return false;
        }
        self.check_clock(done)
    }

    #[cold]
    #[inline(never)]
    fn check_clock(&mut self, done: u64) -> bool {
        let Some(deadline) = self.deadline else {
            self.next_check = u64::MAX;
            return false;
        };
        let now = Instant::now();
        if now >= deadline {
            return true;
        }
        let elapsed = now.duration_since(self.start).as_secs_f64();
        let per_simulation = elapsed / done as f64;
        // Never plan to overshoot: at most half the remaining time until the next look.
        let period = CHECK_PERIOD.as_secs_f64().min(0.5 * deadline.duration_since(now).as_secs_f64());
        let interval = if per_simulation > 0.0 { (period / per_simulation) as u64 } else { MAX_CHECK_INTERVAL };
        self.next_check = done + interval.clamp(1, MAX_CHECK_INTERVAL);
        false
    }

    pub fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budget_splits_simulations_over_threads() {
        let b = Budget::simulations(10);
        assert_eq!((0..3).map(|t| b.simulations_for_thread(t, 3).unwrap()).collect::<Vec<_>>(), vec![4, 3, 3]);
        assert!(Budget { time: None, simulations: None }.validate().is_err());
        assert!(Budget::simulations(0).validate().is_err());
    }

    #[test]
    fn clock_stops_at_the_simulation_budget_and_the_deadline() {
        let mut clock = BudgetClock::new(Instant::now(), None, Some(3));
        assert!(!clock.should_stop(2));
        assert!(clock.should_stop(3));
        // The simulation budget stops a search long before a distant deadline.
        let mut clock = BudgetClock::new(Instant::now(), Some(Duration::from_secs(3600)), Some(3));
        assert!(!clock.should_stop(2));
        assert!(clock.should_stop(3));
        // A deadline alone stops the search, never before it has passed, and the clock is
        // looked at again within `MAX_CHECK_INTERVAL` simulations whatever the measured rate.
        let start = Instant::now();
        let mut clock = BudgetClock::new(start, Some(Duration::from_millis(5)), None);
        let mut n = 0;
        while !clock.should_stop(n) {
            assert!(clock.next_check <= n + MAX_CHECK_INTERVAL);
            n += 1;
        }
        assert!(start.elapsed() >= Duration::from_millis(5));
    }
}
