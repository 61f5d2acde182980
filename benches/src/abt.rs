//! The ABT studies behind the `abt` binary.

use std::time::Duration;

use ubnav_core::solvers::{Abt, AbtConfig, Budget};

use crate::{rocksample_7_8, tag};

type Error = Box<dyn std::error::Error>;

fn arg<T: std::str::FromStr>(args: &[String], i: usize, default: T) -> Result<T, Error>
where
    T::Err: std::fmt::Display,
{
    match args.get(i) {
        Some(s) => s.parse().map_err(|e| format!("argument {}: `{s}`: {e}", i + 1).into()),
        None => Ok(default),
    }
}

/// TAPIR's RockSample settings: exact-MDP heuristic at new leaves, UCB1 with c = 5.
pub fn rocksample_config(budget: Budget, seed: u64) -> AbtConfig {
    AbtConfig { budget, exploration: Some(5.0), use_heuristic: true, seed, ..AbtConfig::default() }
}

/// TAPIR's Tag settings: the model's heuristic (here the exact MDP value), UCB1 with c = 10,
/// at least 5000 particles at a new root.
pub fn tag_config(budget: Budget, seed: u64) -> AbtConfig {
    let mut c = AbtConfig { budget, exploration: Some(10.0), use_heuristic: true, seed, ..AbtConfig::default() };
    c.reinvigoration.min_particles = 5000;
    c.initial_particles = 5000;
    c
}

pub fn throughput(args: &[String]) -> Result<(), Error> {
    let seconds: f64 = arg(args, 0, 1.0)?;
    let repeats: u64 = arg(args, 1, 5)?;
    let time = Duration::from_secs_f64(seconds);
    for (name, is_rs) in [("RockSample(7,8)", true), ("Tag", false)] {
        let mut rates = Vec::new();
        for seed in 0..repeats {
            let (rate, stats) = if is_rs {
                let mut s = Abt::new(rocksample_7_8(), rocksample_config(Budget::time(time), seed))?;
                let p = s.plan()?;
                (p.stats.simulations_per_second(), s.tree_stats())
            } else {
                let mut s = Abt::new(tag(), tag_config(Budget::time(time), seed))?;
                let p = s.plan()?;
                (p.stats.simulations_per_second(), s.tree_stats())
            };
            println!(
                "{name} seed {seed}: {rate:.0} episodes/s, {} entries ({:.2} per episode), {} belief nodes, {:.1} bytes/entry",
                stats.entries,
                stats.entries as f64 / (rate * seconds),
                stats.belief_nodes,
                stats.bytes_per_entry()
            );
            rates.push(rate);
        }
        rates.sort_by(f64::total_cmp);
        println!("{name}: median {:.0} episodes/s over {repeats} plans of {seconds} s", rates[rates.len() / 2]);
    }
    Ok(())
}
