//! How the planner's preferred rollouts end from one place: `rollout_outcomes SCENARIO TARGET
//! X,Y,Z [SINCE_FIX] [N] [SEED]` plays N (2000) rollouts of the policy POMCP and ABT value new
//! leaves by (`RolloutPolicy::Preferred`: a preferred action drawn at random, any action where
//! none is preferred) from the UAV at rest at X,Y,Z with its dead reckoning SINCE_FIX (0)
//! seconds from take-off, each with a target and sensor biases drawn from the scenario's
//! priors, until a terminal step or the horizon. It prints how many reached the target, collided, left the region or ran out of steps, how many
//! of the failures came on a step where no action was preferred, and where most of them were.
use std::collections::BTreeMap;

use ubnav_core::evaluation::Problem;
use ubnav_core::models::uav::UavModel;
use ubnav_core::pomdp::Pomdp;
use ubnav_core::rng::{self, Rng};
use ubnav_core::solvers::search::{DepthRule, RolloutPolicy, Scratch};

#[derive(Default)]
struct Tally {
    reached: usize,
    steps_to_reach: usize,
    collided: usize,
    left_region: usize,
    out_of_steps: usize,
    failed_unguided: usize,
    failures_at: BTreeMap<(i32, i32), usize>,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 3 {
        eprintln!("usage: rollout_outcomes SCENARIO TARGET X,Y,Z [SINCE_FIX] [N] [SEED]");
        std::process::exit(2);
    }
    let from: Vec<f64> = args[2].split(',').map(|v| v.parse().expect("X,Y,Z")).collect();
    let since_fix: f32 = args.get(3).map_or(0.0, |v| v.parse().expect("SINCE_FIX"));
    let n: usize = args.get(4).map_or(2000, |v| v.parse().expect("N"));
    let seed: u64 = args.get(5).map_or(7, |v| v.parse().expect("SEED"));
    let model = match Problem::parse(&format!("uav:{}#{}", args[0], args[1])) {
        Ok(Problem::Uav(model)) => model,
        Ok(_) => unreachable!("a uav: problem is a UAV model"),
        Err(e) => panic!("{e}"),
    };
    let horizon = DepthRule::default().horizon(model.discount()).expect("the scenario's discount");
    let mut rng = rng::seeded(seed);
    let mut tally = Tally::default();
    for _ in 0..n {
        roll_out(&model, [from[0], from[1], from[2]], since_fix, horizon, &mut rng, &mut tally);
    }
    let failed = n - tally.reached;
    println!(
        "{n} rollouts: reached {} ({:.1}%, {:.1} steps on average), collided {}, left the region {}, out of steps {}",
        tally.reached,
        100.0 * tally.reached as f64 / n as f64,
        tally.steps_to_reach as f64 / tally.reached.max(1) as f64,
        tally.collided,
        tally.left_region,
        tally.out_of_steps
    );
    println!("failures on a step with no preferred action: {} of {failed}", tally.failed_unguided);
    let mut places: Vec<_> = tally.failures_at.into_iter().collect();
    places.sort_by_key(|&(_, count)| std::cmp::Reverse(count));
    for ((x, y), count) in places.into_iter().take(8) {
        println!("  {count} ended in the 0.5 m cell at ({:.1}, {:.1})", f64::from(x) / 2.0, f64::from(y) / 2.0);
    }
}

fn roll_out(model: &UavModel, from: [f64; 3], since_fix: f32, horizon: usize, rng: &mut Rng, tally: &mut Tally) {
    let mut state = model.sample_initial_state(rng).expect("an initial state");
    state.position = from;
    (state.forward_velocity, state.lateral_velocity) = (0.0, 0.0);
    state.odometry.error = [0.0, 0.0];
    state.odometry.fixed_at = [from[0], from[1]];
    state.odometry.since_fix = since_fix;
    let mut scratch = Scratch::new(model.num_actions());
    for steps in 1..=horizon {
        let action = RolloutPolicy::Preferred.choose(model, &state, rng, &mut scratch).expect("an action").expect("every action is legal");
        let unguided = scratch.preferred.is_empty();
        let step = model.step(&state, action, rng).expect("a step");
        if step.terminal {
            let p = step.state.position;
            if step.reward > 0.0 {
                tally.reached += 1;
                tally.steps_to_reach += steps;
                return;
            }
            if model.in_region(p) { tally.collided += 1 } else { tally.left_region += 1 }
            tally.failed_unguided += usize::from(unguided);
            *tally.failures_at.entry(((p[0] * 2.0).floor() as i32, (p[1] * 2.0).floor() as i32)).or_default() += 1;
            return;
        }
        state = step.state;
    }
    tally.out_of_steps += 1;
}
