//! The ABT studies behind the `abt` binary.

use std::time::Duration;

use ubnav_core::evaluation::run_episode;
use ubnav_core::solvers::{Abt, AbtConfig, Budget, FromSettings};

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
    let threads: usize = arg(args, 2, 1)?;
    let time = Duration::from_secs_f64(seconds);
    for (name, is_rs) in [("RockSample(7,8)", true), ("Tag", false)] {
        let mut rates = Vec::new();
        for seed in 0..repeats {
            let (rate, stats) = if is_rs {
                let mut s = Abt::new(rocksample_7_8(), AbtConfig { threads, ..rocksample_config(Budget::time(time), seed) })?;
                let p = s.plan()?;
                (p.stats.simulations_per_second(), s.tree_stats())
            } else {
                let mut s = Abt::new(tag(), AbtConfig { threads, ..tag_config(Budget::time(time), seed) })?;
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
        println!("{name}: median {:.0} episodes/s over {repeats} plans of {seconds} s, {threads} thread(s)", rates[rates.len() / 2]);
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

/// `quality rocksample|tag|tag-tapir [episodes] [seconds-per-step] [threads] [first-seed] [c]`: discounted
/// return of closed-loop episodes with `run_episode`, TAPIR's settings, mean ± standard error.
pub fn quality(args: &[String]) -> Result<(), Error> {
    let problem = args.first().map(String::as_str).unwrap_or("rocksample");
    let episodes: u64 = arg(args, 1, 20)?;
    let seconds: f64 = arg(args, 2, 1.0)?;
    let threads: usize = arg(args, 3, 1)?;
    let first: u64 = arg(args, 4, 0)?;
    let exploration: f64 = arg(args, 5, f64::NAN)?;
    let budget = Budget::time(Duration::from_secs_f64(seconds));
    let tune = |c: AbtConfig| if exploration.is_nan() { c } else { AbtConfig { exploration: Some(exploration), ..c } };
    let mut returns = Vec::new();
    for seed in first..first + episodes {
        let (r, stats) = match problem {
            "rocksample" => {
                let model = rocksample_7_8();
                let config = tune(AbtConfig { threads, ..rocksample_config(budget, ubnav_core::solvers::search::derive_seed(seed, 1)) });
                let mut s = Abt::new(&model, config)?;
                let r = run_episode(&mut s, config.initial_particles, 150, seed)?;
                (r, s.tree_stats())
            }
            "tag-tapir" => {
                let model = TapirTag(tag());
                let config = tune(AbtConfig { threads, ..tag_config(budget, ubnav_core::solvers::search::derive_seed(seed, 1)) });
                let mut s = Abt::new(&model, config)?;
                let r = run_episode(&mut s, config.initial_particles, 90, seed)?;
                (r, s.tree_stats())
            }
            "tag" => {
                let model = tag();
                let config = tune(AbtConfig { threads, ..tag_config(budget, ubnav_core::solvers::search::derive_seed(seed, 1)) });
                let mut s = Abt::new(&model, config)?;
                let r = run_episode(&mut s, config.initial_particles, 90, seed)?;
                (r, s.tree_stats())
            }
            other => return Err(format!("unknown problem `{other}` (rocksample, tag or tag-tapir)").into()),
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

/// The change studies' set-ups on the five-obstacle scenario: `box`, target 2 (5.0, 1.0) beside
/// the start, a box 0.8 m high appearing across the way (x 4.3–4.7, y 0.2–1.6); `taller`,
/// target 0 (1.0, 3.0) behind the low obstacle A, which the UAV flies over at 1.3 m, A growing
/// to 1.2 m high so that the UAV must climb higher or go around; `pole`, target 2 again, a
/// full-height pole 0.2 m across appearing on the straight way (x 4.3–4.5, y 0.7–0.9);
/// `gap-pole`, the four-obstacle scenario's target behind the gap between T2 and T3, a pole
/// 0.2 m across appearing in the gap where the UAV flies through it (x 2.9–3.1, y −1.3 to −1.1):
/// it must pass left of it.
pub fn setup_change(name: &str) -> Result<(&'static str, usize, ubnav_core::models::uav::UavChange), Error> {
    use ubnav_core::models::uav::UavChange;
    const FIVE: &str = "paper-five-obstacles";
    match name {
        "gap-pole" => Ok(("paper-four-obstacles-tags", 0, UavChange::AddObstacle { name: "pole-in-the-gap".into(), min: [2.9, -1.3, 0.0], max: [3.1, -1.1, 2.2], tags: vec![] })),
        "box" => Ok((FIVE, 2, UavChange::AddObstacle { name: "box-in-the-way".into(), min: [4.3, 0.2, 0.0], max: [4.7, 1.6, 0.8], tags: vec![] })),
        "pole" => Ok((FIVE, 2, UavChange::AddObstacle { name: "pole-in-the-way".into(), min: [4.3, 0.7, 0.0], max: [4.5, 0.9, 2.2], tags: vec![] })),
        "taller" => Ok((FIVE, 0, UavChange::MoveObstacle { name: "A-low".into(), min: [0.3, 2.0, 0.0], max: [1.7, 2.6, 1.2] })),
        other => Err(format!("unknown set-up `{other}` (box, pole, taller or gap-pole)").into()),
    }
}

/// The UAV model of a built-in scenario and target number, and the ABT configuration its
/// `[planner]` section gives with `budget` and `seed` (the one missions fly with: preferred
/// rollouts rather than the model's optimistic heuristic, which makes ABT hover before the
/// four-obstacle scenario's gap).
pub fn uav(scenario: &str, target: usize, budget: Budget, seed: u64) -> Result<(ubnav_core::models::uav::UavModel, AbtConfig), Error> {
    let text = ubnav_core::scenario::builtin(scenario).ok_or_else(|| format!("no built-in scenario `{scenario}`"))?;
    let s = ubnav_core::scenario::Scenario::from_toml(text, scenario)?;
    Ok((ubnav_core::models::uav::UavModel::new(&s, target)?, AbtConfig::from_settings(&ubnav_core::runtime::planner_settings(&s, budget, 1, seed))))
}

/// `uav-mission [scenario] [target] [seconds] [seed]`: one closed-loop mission, step by step.
pub fn uav_mission(args: &[String]) -> Result<(), Error> {
    let scenario = args.first().map(String::as_str).unwrap_or("paper-four-obstacles-tags");
    let target: usize = arg(args, 1, 0)?;
    let seconds: f64 = arg(args, 2, 1.0)?;
    let seed: u64 = arg(args, 3, 0)?;
    let (model, config) = uav(scenario, target, Budget::time(Duration::from_secs_f64(seconds)), seed)?;
    let mut abt = Abt::new(model.clone(), config)?;
    let r = ubnav_core::evaluation::run_episode_with(&mut abt, config.initial_particles, 60, seed, |step, solver, state| {
        let value = solver.root_value().unwrap_or(f64::NAN);
        println!("step {step}: at {:.2?} root value {value:.1} visits {}", state.position, solver.root_visits());
        Ok(())
    })?;
    println!("return {:.1} steps {} terminal {} episodes/s {:.0}", r.discounted_return, r.steps, r.terminal, r.simulations as f64 / r.planning_time.as_secs_f64());
    Ok(())
}

/// `uav-updates [seconds-per-step] [keep|drop] [scenario] [target] [seed]`: one UAV mission with
/// ABT, printing per step the simulations, the stored entries before and after the update and
/// the update's time — with the past above the root dropped (`drop`, the default) or kept.
pub fn uav_updates(args: &[String]) -> Result<(), Error> {
    use ubnav_core::Pomdp;
    let seconds: f64 = arg(args, 0, 1.0)?;
    let drop_past = match args.get(1).map(String::as_str).unwrap_or("drop") {
        "drop" => true,
        "keep" => false,
        other => return Err(format!("`{other}`: give keep or drop").into()),
    };
    let scenario = args.get(2).map(String::as_str).unwrap_or("paper-five-obstacles");
    let target: usize = arg(args, 3, 0)?;
    let seed: u64 = arg(args, 4, 1)?;
    let (model, config) = uav(scenario, target, Budget::time(Duration::from_secs_f64(seconds)), seed)?;
    let config = AbtConfig { drop_past, ..config };
    let mut abt = Abt::new(model.clone(), config)?;
    let mut world = ubnav_core::rng::seeded(ubnav_core::solvers::search::derive_seed(seed, 2));
    let mut state = model.sample_initial_state(&mut world)?;
    let mut updates = Vec::new();
    for step in 0..60 {
        let plan = abt.plan()?;
        let s = model.step(&state, plan.action, &mut world)?;
        if s.terminal {
            break;
        }
        let before = abt.tree_stats().entries;
        let start = std::time::Instant::now();
        abt.update(plan.action, &s.observation)?;
        let took = start.elapsed().as_secs_f64() * 1e3;
        println!("step {step}: {} episodes, entries {before} -> {}, update {took:.1} ms", plan.stats.simulations, abt.tree_stats().entries);
        updates.push(took);
        state = s.state;
    }
    updates.sort_by(f64::total_cmp);
    println!("updates ({}): median {:.1} ms, longest {:.1} ms", if drop_past { "past dropped" } else { "past kept" }, updates.get(updates.len() / 2).copied().unwrap_or(f64::NAN), updates.last().copied().unwrap_or(f64::NAN));
    Ok(())
}

/// One solver's planning after the change: per chunk, cumulative simulations and seconds
/// (the revision's time included), the action it would take and its root value.
struct Trace {
    handling: &'static str,
    change_seconds: f64,
    kept_visits: u64,
    points: Vec<(u64, f64, usize, f64)>,
}

/// What a solver's plan must achieve, against the reference, to count as good enough.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Judge {
    /// The action is safe and within `x` of the best reference Q-value.
    Action,
    /// That, and the root value is within `x` of the best (which a young tree's optimistic
    /// heuristic values fail, as do the pessimistic values of rollouts).
    ActionAndValue,
}

impl Trace {
    /// The first point from which, at every later point, the plan passes `judge` with margin `x`
    /// against `reference` (Q-values per action).
    fn settle(&self, reference: &[f64], judge: Judge, x: f64, safe: &dyn Fn(usize) -> bool) -> Option<(u64, f64)> {
        let best = reference.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut found = None;
        for &(sims, secs, action, value) in &self.points {
            let value_ok = judge == Judge::Action || (value - best).abs() <= x;
            if reference[action] >= best - x && value_ok && safe(action) {
                found.get_or_insert((sims, secs));
            } else {
                found = None;
            }
        }
        found
    }
}

/// The Q-values of the root actions (−∞ where unvisited) of a tree grown from scratch on the
/// changed model from `belief` with `config`: the reference both solvers' choices are judged by.
fn reference_values(model: &ubnav_core::models::uav::UavModel, belief: ubnav_core::belief::ParticleBelief<ubnav_core::models::uav::UavState>, config: AbtConfig) -> Result<Vec<f64>, Error> {
    use ubnav_core::Pomdp;
    let mut reference = Abt::with_belief(model.clone(), config, belief)?;
    reference.plan()?;
    let mut q = vec![f64::NEG_INFINITY; model.num_actions()];
    for a in reference.root_actions().iter().filter(|a| a.visits > 0) {
        q[a.action] = a.value;
    }
    Ok(q)
}

/// `uav-change [seeds] [simulations-per-step] [chunk] [total] [change-step] [x,…] [set-up]
/// [rollout|heuristic] [ucb|keep]`: the UAV flies a change set-up ([`setup_change`]) with ABT at a
/// fixed simulation budget per step, new leaves valued as the scenario's planner says (`rollout`,
/// the missions' configuration) or by the model's optimistic heuristic, a revised sequence's
/// first action chosen anew by UCB1 or kept (`AbtConfig::keep_actions_on_revision`); after `change-step` actions
/// and the planning of the next one, the change happens. Two identical solvers (same seed, same
/// tree up to then) meet it: one revises its tree, one resets it. Both then plan in chunks of
/// `chunk` simulations up to `total`. Their choices are judged by a third tree grown from
/// scratch on the changed model with `2 · total` simulations (another seed): reported for each
/// quality `x` (a comma-separated list) and [`Judge`], the simulations and seconds (revision
/// included) from which each solver's action stays within `x` of the reference's best Q-value
/// and never flies into the new obstacle (and, judging the value too, its root value stays
/// within `x` of that best).
pub fn uav_change(args: &[String]) -> Result<(), Error> {
    use ubnav_core::Pomdp;
    use ubnav_core::solvers::ChangeHandling;
    let seeds: u64 = arg(args, 0, 10)?;
    let per_step: u64 = arg(args, 1, 100_000)?;
    let chunk: u64 = arg(args, 2, 5_000)?;
    let total: u64 = arg(args, 3, 400_000)?;
    let change_step: usize = arg(args, 4, 1)?;
    let qualities = qualities(args.get(5).map(String::as_str).unwrap_or("3"))?;
    // Every judge at every quality, in the order the rows report them.
    let judged: Vec<(Judge, f64)> = [Judge::Action, Judge::ActionAndValue].into_iter().flat_map(|j| qualities.iter().map(move |&x| (j, x))).collect();
    let setup = args.get(6).map(String::as_str).unwrap_or("box");
    let heuristic = match args.get(7).map(String::as_str).unwrap_or("rollout") {
        "rollout" => false,
        "heuristic" => true,
        other => return Err(format!("`{other}`: give rollout (the scenario's planner) or heuristic (the model's value at new leaves)").into()),
    };
    let keep_actions = match args.get(8).map(String::as_str).unwrap_or("ucb") {
        "ucb" => false,
        "keep" => true,
        other => return Err(format!("`{other}`: give ucb (UCB1 chooses a revised sequence's first action anew) or keep (its old action)").into()),
    };
    let (scenario, target, block) = setup_change(setup)?;
    let mut rows = Vec::new();
    for seed in 0..seeds {
        let (model, config) = uav(scenario, target, Budget::simulations(per_step), seed)?;
        let config = AbtConfig { use_heuristic: heuristic, keep_actions_on_revision: keep_actions, changes: ChangeHandling::Revise, ..config };
        let mut revise = Abt::new(model.clone(), config)?;
        let mut reset = Abt::new(model.clone(), AbtConfig { changes: ChangeHandling::Reset, ..config })?;
        let mut world_rng = ubnav_core::rng::seeded(ubnav_core::solvers::search::derive_seed(seed, 2));
        let mut state = model.sample_initial_state(&mut world_rng)?;
        let mut ended = false;
        for _ in 0..change_step {
            let (a, b) = (revise.plan()?, reset.plan()?);
            assert_eq!(a.action, b.action, "identical solvers");
            let step = revise.model().step(&state, a.action, &mut world_rng)?;
            if step.terminal {
                ended = true;
                break;
            }
            for s in [&mut revise, &mut reset] {
                s.update(a.action, &step.observation)?;
            }
            state = step.state;
        }
        if ended {
            println!("seed {seed}: the mission ended before the change");
            continue;
        }
        // The planning of the current step, which the change interrupts.
        for s in [&mut revise, &mut reset] {
            s.plan()?;
        }
        let mut traces = Vec::new();
        let mut changed_model = model.clone();
        changed_model.change(&block)?;
        if changed_model.collides(state.position) {
            println!("seed {seed}: the UAV is where the obstacle would appear; skipped");
            continue;
        }
        for (name, solver) in [("revise", &mut revise), ("reset", &mut reset)] {
            let report = solver.apply_change(&block)?;
            let mut trace = Trace { handling: name, change_seconds: report.elapsed.as_secs_f64(), kept_visits: solver.root_visits(), points: Vec::new() };
            solver.set_budget(Budget::simulations(chunk))?;
            let (mut sims, mut secs) = (0, report.elapsed.as_secs_f64());
            while sims < total {
                let plan = solver.plan()?;
                sims += plan.stats.simulations;
                secs += plan.stats.elapsed.as_secs_f64();
                trace.points.push((sims, secs, plan.action, solver.root_value().unwrap_or(f64::NAN)));
            }
            if name != "reset" {
                println!(
                    "seed {seed} {name}: revision flagged {} entries ({} affected) and {} crossed rollouts, revised {} and deleted {} sequences in {:.3} s ({} model steps), index {} points; root visits kept {}",
                    report.flagged_entries, report.affected_entries, report.reached_rollouts, report.revised_sequences, report.deleted_sequences, trace.change_seconds, report.model_steps, report.indexed_entries, trace.kept_visits
                );
            }
            traces.push(trace);
        }
        let reference = reference_values(&changed_model, reset.belief().clone(), AbtConfig { budget: Budget::simulations(2 * total), seed: ubnav_core::solvers::search::derive_seed(seed, 3), ..config })?;
        // An action is safe when flying it from the UAV's real state never hits the new obstacle.
        let safe = |action: usize| {
            let mut rng = ubnav_core::rng::seeded(7);
            (0..200).all(|_| {
                let s = changed_model.step(&state, action, &mut rng).expect("model step");
                !(s.terminal && s.reward == -70.0)
            })
        };
        let best = reference.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut row = Vec::new();
        for t in &traces {
            let last = t.points.last().expect("planned");
            let settled: Vec<Option<(u64, f64)>> = judged.iter().map(|&(j, x)| t.settle(&reference, j, x, &safe)).collect();
            let shown: Vec<String> = judged.iter().zip(&settled).map(|((j, x), s)| format!("{j:?} {x}: {}", s.map_or("never".into(), |(n, secs)| format!("{n} simulations, {secs:.3} s")))).collect();
            println!(
                "seed {seed} {:>9}: final action {} ({}, reference Q {:.1}), value {:.1}, reference best {best:.1}; settled: {}",
                t.handling,
                changed_model.action_name(last.2),
                if safe(last.2) { "safe" } else { "UNSAFE" },
                reference[last.2],
                last.3,
                shown.join("; ")
            );
            row.push(settled);
        }
        rows.push(row);
    }
    for (k, &(judge, x)) in judged.iter().enumerate() {
        for (i, name) in ["revise", "reset"].iter().enumerate() {
            let mut sims: Vec<f64> = rows.iter().map(|r| r[i][k].map_or(f64::NAN, |s| s.0 as f64)).collect();
            let mut secs: Vec<f64> = rows.iter().map(|r| r[i][k].map_or(f64::NAN, |s| s.1)).collect();
            let never = secs.iter().filter(|s| s.is_nan()).count();
            println!(
                "{judge:?}, x = {x}: {name:>6}: median over {} runs {:.0} simulations / {:.3} s (revision included; never within {total}: {never})",
                rows.len(),
                median_or_never(&mut sims),
                median_or_never(&mut secs)
            );
        }
    }
    Ok(())
}

/// The median, a run that never settled counting as later than any that did (NaN when more
/// than half never did).
fn median_or_never(values: &mut [f64]) -> f64 {
    // `f64::NAN` is a positive NaN, which `total_cmp` orders after every number.
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied().unwrap_or(f64::NAN)
}

/// A comma-separated list of positive qualities, e.g. `1,2,3`.
fn qualities(text: &str) -> Result<Vec<f64>, Error> {
    text.split(',')
        .map(|x| match x.trim().parse::<f64>() {
            Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
            _ => Err(format!("quality `{x}`: give positive numbers separated by commas, e.g. 1,2,3").into()),
        })
        .collect()
}

/// Tag with TAPIR's default heuristic instead of the model's exact MDP value: the opponent is
/// caught after `d / 0.2` steps (`d` the Manhattan distance, 0.2 the opponent's probability of
/// staying), worth `−(1 − γⁿ)/(1 − γ) + 10 γⁿ` (TAPIR `TagModel::solveHeuristic`).
#[derive(Debug, Clone, Default)]
pub struct TapirTag(pub ubnav_core::models::tag::Tag);

impl ubnav_core::Pomdp for TapirTag {
    type State = ubnav_core::models::tag::TagState;
    type Observation = ubnav_core::models::tag::TagObservation;
    fn num_actions(&self) -> usize {
        self.0.num_actions()
    }
    fn discount(&self) -> f64 {
        self.0.discount()
    }
    fn reward_range(&self) -> (f64, f64) {
        self.0.reward_range()
    }
    fn sample_initial_state(&self, rng: &mut ubnav_core::Rng) -> Result<Self::State, ubnav_core::ModelError> {
        self.0.sample_initial_state(rng)
    }
    #[inline]
    fn step(&self, s: &Self::State, a: usize, rng: &mut ubnav_core::Rng) -> Result<ubnav_core::Step<Self::State, Self::Observation>, ubnav_core::ModelError> {
        self.0.step(s, a, rng)
    }
    fn preferred_actions(&self, s: &Self::State, out: &mut Vec<usize>) -> Result<(), ubnav_core::ModelError> {
        self.0.preferred_actions(s, out)
    }
    fn heuristic_value(&self, s: &Self::State) -> Result<Option<f64>, ubnav_core::ModelError> {
        let Some((ox, oy)) = s.opponent() else { return Ok(Some(0.0)) };
        let (rx, ry) = s.robot();
        let c = self.0.config();
        let d = f64::from(rx.abs_diff(ox)) + f64::from(ry.abs_diff(oy));
        let n = d / (1.0 - c.opponent_move_probability);
        let g = c.discount.powf(n);
        Ok(Some(c.move_reward * (1.0 - g) / (1.0 - c.discount) + g * c.tag_reward))
    }
    fn local_transform(&self, s: &Self::State, a: usize, o: &Self::Observation, rng: &mut ubnav_core::Rng) -> Result<Option<Self::State>, ubnav_core::ModelError> {
        self.0.local_transform(s, a, o, rng)
    }
    fn observation_probability(&self, s: &Self::State, a: usize, o: &Self::Observation) -> Result<Option<f64>, ubnav_core::ModelError> {
        self.0.observation_probability(s, a, o)
    }
}

/// `uav-missions [runs] [simulations-per-step] [change-step] [first-seed] [set-up]`: whole
/// missions of a change set-up ([`setup_change`]), the change happening before step
/// `change-step` (or as soon after as it does not crush the UAV), once with the tree revised,
/// once reset and once as `Auto` decides, same seeds. Reported per handling: missions that detect the target, collisions
/// (and how many of them started their last step within one step's reach of the new obstacle),
/// mean discounted return ± standard error, planning time (the revision included) per mission
/// and at the step of the change.
pub fn uav_missions(args: &[String]) -> Result<(), Error> {
    use ubnav_core::solvers::ChangeHandling;
    let runs: u64 = arg(args, 0, 20)?;
    let per_step: u64 = arg(args, 1, 50_000)?;
    let change_step: usize = arg(args, 2, 1)?;
    let first: u64 = arg(args, 3, 0)?;
    let (scenario, target, block) = setup_change(args.get(4).map(String::as_str).unwrap_or("box"))?;
    let new_obstacle = match &block {
        ubnav_core::models::uav::UavChange::AddObstacle { min, max, .. } | ubnav_core::models::uav::UavChange::MoveObstacle { min, max, .. } => ubnav_core::geometry::Aabb::new(*min, *max),
        other => return Err(format!("set-up change {other:?} has no obstacle").into()),
    };
    for handling in [ChangeHandling::Revise, ChangeHandling::Reset, ChangeHandling::Auto] {
        let (mut returns, mut detections, mut collisions, mut near_change) = (Vec::new(), 0, 0, 0);
        let (mut planning, mut at_change) = (0.0, 0.0);
        let (mut resets, mut shares) = (0, Vec::new());
        for seed in first..first + runs {
            let (model, config) = uav(scenario, target, Budget::simulations(per_step), ubnav_core::solvers::search::derive_seed(seed, 1))?;
            let reach = model.reach().0 + model.collision_radius();
            let config = AbtConfig { changes: handling, ..config };
            let mut abt = Abt::new(model, config)?;
            let mut revision = 0.0;
            let mut pending = true;
            let mut last = [f64::NAN; 3];
            let r = ubnav_core::evaluation::run_episode_with(&mut abt, config.initial_particles, 40, seed, |step, solver, state| {
                last = state.position;
                if !pending || step < change_step {
                    return Ok(());
                }
                let mut probe = solver.model().clone();
                probe.change(&block).map_err(|e| ubnav_core::solvers::SolverError::InvalidConfig(e.to_string()))?;
                if !probe.collides(state.position) {
                    pending = false;
                    let report = solver.apply_change(&block)?;
                    revision = report.elapsed.as_secs_f64();
                    resets += usize::from(report.reset);
                    shares.extend(report.affected_share);
                }
                Ok(())
            })?;
            planning += r.planning_time.as_secs_f64() + revision;
            at_change += revision;
            // Detection ends the mission with the detection reward; a collision with −70.
            let detected = r.terminal && r.undiscounted_return > 0.0;
            detections += usize::from(detected);
            if r.terminal && !detected {
                collisions += 1;
                near_change += usize::from(new_obstacle.distance_squared(last).sqrt() <= reach);
            }
            returns.push(r.discounted_return);
        }
        let (mean, se) = mean_se(&returns);
        println!(
            "{handling:?}: {detections}/{runs} detected, {collisions} collisions ({near_change} from within a step of the new obstacle), return {mean:.1} ± {se:.1}, planning {:.2} s per mission (revision {:.3} s), tree reset at {resets} changes{}",
            planning / runs as f64,
            at_change / runs as f64,
            if shares.is_empty() { String::new() } else { format!(" (estimated affected shares {:.2}–{:.2})", shares.iter().copied().fold(f64::INFINITY, f64::min), shares.iter().copied().fold(f64::NEG_INFINITY, f64::max)) }
        );
    }
    Ok(())
}
