//! Prints POMCP's simulations per second on the benchmark problems, one and two threads.
//! Run: `cargo run --release -p ubnav-benches --bin throughput [seconds-per-plan] [repeats]`.

use std::time::Duration;

use ubnav_benches::{rocksample_7_8, simulations_per_second, tag};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn report(name: &str, threads: usize, rates: Vec<f64>, seconds: f64) {
    let n = rates.len();
    let best = rates.iter().copied().fold(0.0, f64::max);
    println!(
        "{name} threads {threads}: median {:.0} best {best:.0} simulations/s ({n} plans of {seconds} s)",
        median(rates)
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1.0);
    let repeats: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(5);
    let time = Duration::from_secs_f64(seconds);
    for threads in [1, 2] {
        let rates = (0..repeats)
            .map(|seed| simulations_per_second(rocksample_7_8(), threads, time, seed))
            .collect::<Result<Vec<_>, _>>()?;
        report("RockSample(7,8)", threads, rates, seconds);
    }
    for threads in [1, 2] {
        let rates = (0..repeats)
            .map(|seed| simulations_per_second(tag(), threads, time, seed))
            .collect::<Result<Vec<_>, _>>()?;
        report("Tag", threads, rates, seconds);
    }
    Ok(())
}
