//! The ABT studies behind the `abt` binary.

use std::time::Duration;

use ubnav_core::evaluation::run_episode;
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

/// Mean and standard error.
pub fn mean_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, (var / n).sqrt())
}

/// `quality rocksample|tag [episodes] [seconds-per-step] [threads] [first-seed]`: discounted
/// return of closed-loop episodes with `run_episode`, TAPIR's settings, mean ± standard error.
pub fn quality(args: &[String]) -> Result<(), Error> {
    let problem = args.first().map(String::as_str).unwrap_or("rocksample");
    let episodes: u64 = arg(args, 1, 20)?;
    let seconds: f64 = arg(args, 2, 1.0)?;
    let threads: usize = arg(args, 3, 1)?;
    let first: u64 = arg(args, 4, 0)?;
    let budget = Budget::time(Duration::from_secs_f64(seconds));
    let mut returns = Vec::new();
    for seed in first..first + episodes {
        let (r, stats) = match problem {
            "rocksample" => {
                let model = rocksample_7_8();
                let config = AbtConfig { threads, ..rocksample_config(budget, ubnav_core::solvers::search::derive_seed(seed, 1)) };
                let mut s = Abt::new(&model, config)?;
                let r = run_episode(&mut s, config.initial_particles, 150, seed)?;
                (r, s.tree_stats())
            }
            "tag" => {
                let model = tag();
                let config = AbtConfig { threads, ..tag_config(budget, ubnav_core::solvers::search::derive_seed(seed, 1)) };
                let mut s = Abt::new(&model, config)?;
                let r = run_episode(&mut s, config.initial_particles, 90, seed)?;
                (r, s.tree_stats())
            }
            other => return Err(format!("unknown problem `{other}` (rocksample or tag)").into()),
        };
        println!(
            "{problem} seed {seed}: return {:.3} steps {} terminal {} episodes/s {:.0} entries {} ({:.0} MB, {:.1} B/entry) resets {}",
            r.discounted_return,
            r.steps,
            r.terminal,
            r.simulations as f64 / r.planning_time.as_secs_f64(),
            stats.entries,
            stats.bytes as f64 / 1e6,
            stats.bytes_per_entry(),
            r.belief_resets
        );
        returns.push(r.discounted_return);
    }
    let (mean, se) = mean_se(&returns);
    println!("{problem}: discounted return {mean:.3} ± {se:.3} (standard error) over {} episodes at {seconds} s per step, {threads} thread(s)", returns.len());
    Ok(())
}
