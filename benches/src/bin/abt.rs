//! ABT studies in release mode: `cargo run --release -p ubnav-benches --bin abt -- <study> [args]`.
//!
//! - `throughput [seconds] [repeats] [threads]`: episodes per second of a first plan,
//!   RockSample(7,8) with the exact-MDP heuristic and Tag, and memory per stored entry.
//! - `quality rocksample|tag|tag-tapir [episodes] [seconds] [threads] [first-seed] [c]`:
//!   closed-loop discounted return with TAPIR's settings (mean ± standard error); `tag-tapir`
//!   uses TAPIR's distance heuristic instead of the model's exact MDP value.
//! - `uav-mission [scenario] [target] [seconds] [seed]`: one UAV mission, step by step.
//! - `uav-change [seeds] [simulations-per-step] [chunk] [total] [change-step] [x,…] [set-up]
//!   [rollout|heuristic] [ucb|keep]`: an obstacle appears in the UAV's way; revised tree and reset tree
//!   compared in simulations and seconds (revision included) until their action stays safe and
//!   within each `x` of the best Q-value of a reference tree grown on the changed model.
//! - `uav-updates [seconds] [keep|drop] [scenario] [target] [seed]`: one UAV mission, the time
//!   of each update with the past above the root dropped or kept.
//! - `uav-missions [runs] [simulations-per-step] [change-step] [first-seed] [set-up]`: whole
//!   missions with the change, revise, reset and auto.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let study = args.next().unwrap_or_else(|| "throughput".into());
    let rest: Vec<String> = args.collect();
    match study.as_str() {
        "throughput" => ubnav_benches::abt::throughput(&rest),
        "quality" => ubnav_benches::abt::quality(&rest),
        "uav-mission" => ubnav_benches::abt::uav_mission(&rest),
        "uav-change" => ubnav_benches::abt::uav_change(&rest),
        "uav-updates" => ubnav_benches::abt::uav_updates(&rest),
        "uav-missions" => ubnav_benches::abt::uav_missions(&rest),
        other => Err(format!("unknown study `{other}`").into()),
    }
}
