//! ABT studies in release mode: `cargo run --release -p ubnav-benches --bin abt -- <study> [args]`.
//!
//! - `throughput [seconds] [repeats]`: episodes per second of a first plan, RockSample(7,8) with
//!   the exact-MDP heuristic and Tag, one thread, and memory per stored entry.
//! - `quality rocksample|tag [episodes] [seconds] [threads] [first-seed]`: closed-loop discounted
//!   return with TAPIR's settings (mean ± standard error).
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let study = args.next().unwrap_or_else(|| "throughput".into());
    let rest: Vec<String> = args.collect();
    match study.as_str() {
        "throughput" => ubnav_benches::abt::throughput(&rest),
        "quality" => ubnav_benches::abt::quality(&rest),
        "uav-mission" => ubnav_benches::abt::uav_mission(&rest),
        "uav-change" => ubnav_benches::abt::uav_change(&rest),
        "uav-missions" => ubnav_benches::abt::uav_missions(&rest),
        other => Err(format!("unknown study `{other}`").into()),
    }
}
