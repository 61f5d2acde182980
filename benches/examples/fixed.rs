//! A fixed-work POMCP run for profiling (`valgrind --tool=callgrind`): one plan of N simulations.
use ubnav_benches::{pomcp_config, rocksample_7_8, tag};
use ubnav_core::solvers::{Budget, Pomcp};
fn main() {
    let n: u64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(20_000);
    let threads: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(1);
    let model = std::env::args().nth(3).unwrap_or_else(|| "rocksample".into());
    let config = pomcp_config(Budget::simulations(n), threads, 1);
    let p = match model.as_str() {
        "tag" => Pomcp::new(tag(), config).unwrap().plan().unwrap(),
        _ => Pomcp::new(rocksample_7_8(), config).unwrap().plan().unwrap(),
    };
    println!("action {} steps {} sims/s {:.0}", p.action, p.stats.model_steps, p.stats.simulations_per_second());
}
