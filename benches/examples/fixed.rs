//! A fixed-work POMCP run for profiling (`valgrind --tool=callgrind`): one plan of N simulations.
use ubnav_benches::{pomcp_config, rocksample_7_8};
use ubnav_core::solvers::{Budget, Pomcp};
fn main() {
    let n: u64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(20_000);
    let threads: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(1);
    let mut solver = Pomcp::new(rocksample_7_8(), pomcp_config(Budget::simulations(n), threads, 1)).unwrap();
    let p = solver.plan().unwrap();
    println!("action {} steps {} sims/s {:.0}", p.action, p.stats.model_steps, p.stats.simulations_per_second());
}
