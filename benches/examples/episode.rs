//! A fixed-work episode for profiling (`valgrind --tool=callgrind`) and for comparing two
//! builds: `episode SOLVER PROBLEM SIMULATIONS STEPS SEED [legal|smart]` plans, acts and follows the belief
//! for at most STEPS steps with a simulation budget, as `ubnav benchmark` does (a UAV problem
//! with its scenario's planner settings), and prints only what a seed decides (the same on
//! every machine), so that two builds can be diffed.
use ubnav_core::evaluation::{Knowledge, Problem, SolverChoices, record_episode};
use ubnav_core::solvers::{Budget, SolverKind};
use ubnav_core::with_problem;

type Error = Box<dyn std::error::Error>;

fn arg<T: std::str::FromStr>(args: &[String], i: usize, name: &str) -> Result<T, Error> {
    let usage = "usage: episode SOLVER PROBLEM SIMULATIONS STEPS SEED [KNOWLEDGE]";
    args.get(i).ok_or_else(|| format!("{usage}: {name} missing"))?.parse().map_err(|_| format!("{usage}: bad {name} `{}`", args[i]).into())
}

fn main() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kind = SolverKind::parse(&arg::<String>(&args, 0, "SOLVER")?)?;
    let problem = Problem::parse(&arg::<String>(&args, 1, "PROBLEM")?)?;
    let (simulations, steps, seed): (u64, usize, u64) = (arg(&args, 2, "SIMULATIONS")?, arg(&args, 3, "STEPS")?, arg(&args, 4, "SEED")?);
    let knowledge = args.get(5).map(|k| Knowledge::parse(k)).transpose()?;
    let choices = SolverChoices { budget: Some(Budget::simulations(simulations)), knowledge, seed, ..SolverChoices::default() };
    let settings = choices.settings(problem.scenario())?;
    let lines = with_problem!(&problem, m => record_episode(kind, m, &settings, steps, seed).map(|(result, history)| {
        format!(
            "actions {:?}\nrewards {:?}\nreturn {} steps {} simulations {} model_steps {} belief_resets {}",
            history.actions, history.rewards, result.discounted_return, result.steps, result.simulations, result.model_steps, result.belief_resets
        )
    }))?;
    println!("{lines}");
    Ok(())
}
