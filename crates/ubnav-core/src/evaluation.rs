//! Solvers against problems: the closed loop of planning, acting in a simulated world and
//! following the observations (`ubnav benchmark`), and search throughput (`ubnav bench`).
//!
//! Problems are named as on the command line: `tiger`, `rocksample-N-K`, `tag`, and
//! `uav:SCENARIO` (a scenario file or a built-in scenario name; `uav:SCENARIO#T` picks target
//! location number T, default 0).

use std::path::Path;
use std::time::Duration;

use crate::error::{ModelError, ScenarioError};
use crate::models::rocksample::{RockSample, RockSampleConfig};
use crate::models::tag::{Tag, TagConfig};
use crate::models::tiger::{Tiger, TigerConfig};
use crate::models::uav::UavModel;
use crate::pomdp::{ActionId, Pomdp};
use crate::rng;
use crate::scenario::{self, Scenario};
use crate::solvers::search::derive_seed;
use crate::solvers::{AnySolver, Budget, OnlineSolver, Prior, RolloutPolicy, SolverError, SolverKind, SolverSettings};

/// A benchmark problem built from its name.
#[derive(Debug)]
pub enum Problem {
    Tiger(Tiger),
    RockSample(RockSample),
    Tag(Tag),
    Uav(UavModel),
}

impl Problem {
    pub fn parse(spec: &str) -> Result<Problem, ScenarioError> {
        let bad = |problem: String| ScenarioError::new(spec, "(problem)", problem);
        if spec == "tiger" {
            return Tiger::new(TigerConfig::default()).map(Problem::Tiger);
        }
        if spec == "tag" {
            return Tag::new(TagConfig::default()).map(Problem::Tag);
        }
        if let Some(rest) = spec.strip_prefix("rocksample-") {
            let parsed = rest.split_once('-').and_then(|(n, k)| Some((n.parse().ok()?, k.parse().ok()?)));
            let (n, k) = parsed.ok_or_else(|| bad("expected rocksample-N-K with whole numbers N and K, e.g. rocksample-7-8".into()))?;
            return RockSample::new(RockSampleConfig::new(n, k)).map(Problem::RockSample);
        }
        if let Some(rest) = spec.strip_prefix("uav:") {
            let (source, target) = match rest.rsplit_once('#') {
                Some((s, t)) => (s, t.parse::<usize>().map_err(|_| bad(format!("`{t}` after # is not a target number")))?),
                None => (rest, 0),
            };
            let scenario = match scenario::builtin(source) {
                Some(text) if !Path::new(source).exists() => Scenario::from_toml(text, source)?,
                _ => Scenario::load(Path::new(source))?,
            };
            return UavModel::new(&scenario, target).map(Problem::Uav);
        }
        Err(bad("unknown problem; expected tiger, rocksample-N-K, tag or uav:SCENARIO[#TARGET]".into()))
    }
}

impl Problem {
    /// The scenario of a UAV problem (whose `[planner]` section its solvers follow), else None.
    pub fn scenario(&self) -> Option<&Scenario> {
        match self {
            Problem::Uav(m) => Some(m.scenario()),
            _ => None,
        }
    }
}

/// Runs `$body` with `$m` bound to the problem's model, whatever its type.
#[macro_export]
macro_rules! with_problem {
    ($problem:expr, $m:ident => $body:expr) => {
        match $problem {
            $crate::evaluation::Problem::Tiger($m) => $body,
            $crate::evaluation::Problem::RockSample($m) => $body,
            $crate::evaluation::Problem::Tag($m) => $body,
            $crate::evaluation::Problem::Uav($m) => $body,
        }
    };
}

/// How much domain knowledge the solver uses (the POMCP paper's levels 1 and 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Knowledge {
    /// Uniformly random legal actions in rollouts; no priors.
    Legal,
    /// The model's preferred actions in rollouts and as tree priors.
    Smart,
}

/// The virtual visits and value (in units of the model's reward range) a preferred action
/// starts with under `Knowledge::Smart` (Silver & Veness's `SmartTreeCount`/`SmartTreeValue`):
/// the whole range, an optimistic start that real visits correct (a pessimistic one keeps the
/// search off the preferred actions).
pub const SMART_PRIOR: Prior = Prior { visits: 10, value: 1.0 };

impl Knowledge {
    pub fn parse(name: &str) -> Result<Self, String> {
        match name {
            "legal" => Ok(Knowledge::Legal),
            "smart" => Ok(Knowledge::Smart),
            other => Err(format!("knowledge must be `legal` or `smart`, got `{other}`")),
        }
    }

    /// Sets the rollout policy and the preferred actions' prior of `settings`.
    pub fn apply(self, settings: &mut SolverSettings) {
        (settings.rollout, settings.preferred_prior) = self.settings();
    }

    fn settings(self) -> (RolloutPolicy, Option<Prior>) {
        match self {
            Knowledge::Legal => (RolloutPolicy::Uniform, None),
            Knowledge::Smart => (RolloutPolicy::Preferred, Some(SMART_PRIOR)),
        }
    }
}

/// How a new leaf of the search tree is valued: by a rollout (POMCP's default) or by the
/// model's heuristic value, e.g. RockSample's and Tag's exact fully observed MDP value (ABT's
/// default, as in TAPIR). A model without a heuristic falls back to rollouts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeafValue {
    Rollout,
    Heuristic,
}

impl LeafValue {
    pub fn parse(name: &str) -> Result<Self, String> {
        match name {
            "rollout" => Ok(LeafValue::Rollout),
            "heuristic" => Ok(LeafValue::Heuristic),
            other => Err(format!("leaf value must be `rollout` or `heuristic`, got `{other}`")),
        }
    }

    pub fn uses_heuristic(self) -> bool {
        self == LeafValue::Heuristic
    }
}

/// The particles of the initial belief when neither the caller nor a scenario says.
pub const DEFAULT_PARTICLES: usize = 1000;

/// What a caller chose of a solver; what it leaves `None` is the problem's default. A UAV
/// problem (one with a scenario) plans as its scenario's `[planner]` section says: the planning
/// time, the rollouts, the leaf values and the particles, as its missions do. Other problems
/// take the solvers' defaults (uniform rollouts, no priors) and need a budget.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverChoices {
    pub budget: Option<Budget>,
    pub threads: usize,
    pub knowledge: Option<Knowledge>,
    pub leaf: Option<LeafValue>,
    pub exploration: Option<f64>,
    pub particles: Option<usize>,
    pub seed: u64,
}

impl Default for SolverChoices {
    fn default() -> Self {
        Self { budget: None, threads: 1, knowledge: None, leaf: None, exploration: None, particles: None, seed: 0 }
    }
}

impl SolverChoices {
    /// The solver settings for a problem with `scenario` (or none): the scenario's planner
    /// settings (else the solvers' defaults) with the choices made applied.
    pub fn settings(&self, scenario: Option<&Scenario>) -> Result<SolverSettings, SolverError> {
        let budget = self.budget(scenario)?;
        let mut s = match scenario {
            Some(sc) => crate::runtime::planner_settings(sc, budget, self.threads, self.seed),
            None => SolverSettings::new(budget, self.threads, self.seed, DEFAULT_PARTICLES),
        };
        if let Some(k) = self.knowledge {
            k.apply(&mut s);
        }
        s.use_heuristic = self.leaf.map(LeafValue::uses_heuristic).or(s.use_heuristic);
        s.exploration = self.exploration.or(s.exploration);
        s.initial_particles = self.particles.unwrap_or(s.initial_particles);
        Ok(s)
    }

    /// The budget given, else the scenario's planning time.
    fn budget(&self, scenario: Option<&Scenario>) -> Result<Budget, SolverError> {
        let budget = match (self.budget, scenario) {
            (Some(b), _) => b,
            (None, Some(s)) => Budget::time(crate::seconds::duration("planner.planning_time", s.planner.planning_time).map_err(|e| SolverError::InvalidConfig(e.to_string()))?),
            (None, None) => return Err(SolverError::InvalidConfig("this problem has no scenario planning time: give a planning time or a number of simulations".into())),
        };
        budget.validate()?;
        Ok(budget)
    }
}

/// One episode's result.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EpisodeResult {
    pub discounted_return: f64,
    pub undiscounted_return: f64,
    pub steps: usize,
    /// Whether the episode ended in a terminal state (rather than at the step limit).
    pub terminal: bool,
    pub simulations: u64,
    pub model_steps: u64,
    pub planning_time: Duration,
    /// Steps whose belief could not follow the observation and was rebuilt from the initial
    /// belief (counted; the episode goes on).
    pub belief_resets: usize,
}

/// Plans with the solver `kind` at every step, acts in a world simulated by the same model,
/// and follows the real observation, until a terminal state or `max_steps`. The world and the
/// solver draw from streams derived from `seed` (the settings' seed is replaced), so a
/// simulation budget makes the episode reproducible.
pub fn run_solver_episode<M>(kind: SolverKind, model: &M, settings: &SolverSettings, max_steps: usize, seed: u64) -> Result<EpisodeResult, SolverError>
where
    M: Pomdp + Sync,
    M::State: Send + Sync,
    M::Observation: Send + Sync,
{
    record_episode(kind, model, settings, max_steps, seed).map(|(result, _)| result)
}

/// The closed loop with any on-line solver: plan, act in the world simulated by the solver's
/// model (stream `derive_seed(seed, 2)`), follow the observation. When the belief cannot follow
/// an observation, the solver restarts from `particles` fresh samples of the initial belief
/// (counted in `belief_resets`).
pub fn run_episode<S: OnlineSolver>(solver: &mut S, particles: usize, max_steps: usize, seed: u64) -> Result<EpisodeResult, SolverError> {
    run_episode_with(solver, particles, max_steps, seed, |_, _, _| Ok(()))
}

/// [`run_episode`] with `before_plan(step, solver, world_state)` called before every plan (step
/// 0 first), for example to change the model mid-mission (the world is simulated by the
/// solver's model, so a change applied to the solver changes the world too).
pub fn run_episode_with<S: OnlineSolver>(
    solver: &mut S,
    particles: usize,
    max_steps: usize,
    seed: u64,
    before_plan: impl FnMut(usize, &mut S, &<S::Model as Pomdp>::State) -> Result<(), SolverError>,
) -> Result<EpisodeResult, SolverError> {
    episode_loop(solver, particles, max_steps, seed, before_plan, None)
}

/// What happened in an episode: the states (the initial one, then one after each action), the
/// actions, the observations and the rewards that followed them.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeHistory<S, O> {
    pub states: Vec<S>,
    pub actions: Vec<ActionId>,
    pub observations: Vec<O>,
    pub rewards: Vec<f64>,
}

impl<S, O> Default for EpisodeHistory<S, O> {
    fn default() -> Self {
        Self { states: Vec::new(), actions: Vec::new(), observations: Vec::new(), rewards: Vec::new() }
    }
}

/// [`run_episode`] keeping the episode's history.
pub fn run_recorded_episode<S: OnlineSolver>(solver: &mut S, particles: usize, max_steps: usize, seed: u64) -> Result<(EpisodeResult, EpisodeHistory<<S::Model as Pomdp>::State, <S::Model as Pomdp>::Observation>), SolverError> {
    let mut history = EpisodeHistory::default();
    let result = episode_loop(solver, particles, max_steps, seed, |_, _, _| Ok(()), Some(&mut history))?;
    Ok((result, history))
}

/// [`run_solver_episode`] keeping the episode's history.
pub fn record_episode<M>(kind: SolverKind, model: &M, settings: &SolverSettings, max_steps: usize, seed: u64) -> Result<(EpisodeResult, EpisodeHistory<M::State, M::Observation>), SolverError>
where
    M: Pomdp + Sync,
    M::State: Send + Sync,
    M::Observation: Send + Sync,
{
    let settings = SolverSettings { seed: solver_seed(seed), ..*settings };
    let mut solver = AnySolver::new(kind, model, &settings)?;
    run_recorded_episode(&mut solver, settings.initial_particles, max_steps, seed)
}

/// The seed of the solver in the episode of `seed` (its initial belief and search).
pub fn solver_seed(seed: u64) -> u64 {
    derive_seed(seed, 1)
}

/// The seed of the simulated world in the episode of `seed` (its true state and the model's
/// draws when it acts), which is also the stream a depleted belief is drawn again from.
pub fn world_seed(seed: u64) -> u64 {
    derive_seed(seed, 2)
}

type History<S> = EpisodeHistory<<<S as OnlineSolver>::Model as Pomdp>::State, <<S as OnlineSolver>::Model as Pomdp>::Observation>;

fn episode_loop<S: OnlineSolver>(
    solver: &mut S,
    particles: usize,
    max_steps: usize,
    seed: u64,
    mut before_plan: impl FnMut(usize, &mut S, &<S::Model as Pomdp>::State) -> Result<(), SolverError>,
    mut history: Option<&mut History<S>>,
) -> Result<EpisodeResult, SolverError> {
    let mut world = rng::seeded(world_seed(seed));
    let mut state = solver.model().sample_initial_state(&mut world)?;
    let gamma = solver.model().discount();
    let mut result = EpisodeResult::default();
    let mut weight = 1.0;
    if let Some(h) = history.as_deref_mut() {
        h.states.push(state.clone());
    }
    while result.steps < max_steps {
        before_plan(result.steps, solver, &state)?;
        let plan = solver.plan()?;
        result.simulations += plan.stats.simulations;
        result.model_steps += plan.stats.model_steps;
        result.planning_time += plan.stats.elapsed;
        let step = solver.model().step(&state, plan.action, &mut world)?;
        result.steps += 1;
        result.discounted_return += weight * step.reward;
        result.undiscounted_return += step.reward;
        weight *= gamma;
        if let Some(h) = history.as_deref_mut() {
            h.states.push(step.state.clone());
            h.actions.push(plan.action);
            h.observations.push(step.observation.clone());
            h.rewards.push(step.reward);
        }
        if step.terminal {
            result.terminal = true;
            break;
        }
        match solver.update(plan.action, &step.observation) {
            Ok(_) => {}
            Err(SolverError::BeliefDepleted { .. }) => {
                result.belief_resets += 1;
                let belief = crate::belief::ParticleBelief::initial(solver.model(), particles, &mut world)?;
                solver.reset(belief)?;
            }
            Err(e) => return Err(e),
        }
        state = step.state;
    }
    Ok(result)
}

/// Search throughput from the initial belief.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Throughput {
    pub simulations_per_second: f64,
    pub model_steps_per_second: f64,
    pub simulations: u64,
    pub seconds: f64,
    /// ABT: bytes of the stored policy per history entry, everything included.
    pub bytes_per_entry: Option<f64>,
}

/// One search of `duration` by the solver `kind` from the model's initial belief.
pub fn measure_search<M>(kind: SolverKind, model: &M, settings: &SolverSettings, duration: Duration) -> Result<Throughput, SolverError>
where
    M: Pomdp + Sync,
    M::State: Send + Sync,
    M::Observation: Send + Sync,
{
    let mut solver = AnySolver::new(kind, model, &SolverSettings { budget: Budget::time(duration), ..*settings })?;
    let stats = solver.plan()?.stats;
    let bytes_per_entry = match &solver {
        AnySolver::Abt(abt) => Some(abt.tree_stats().bytes_per_entry()),
        _ => None,
    };
    Ok(Throughput { bytes_per_entry, ..throughput(&stats) })
}

fn throughput(stats: &crate::solvers::PlanStats) -> Throughput {
    let seconds = stats.elapsed.as_secs_f64().max(1e-9);
    Throughput {
        simulations_per_second: stats.simulations as f64 / seconds,
        model_steps_per_second: stats.model_steps as f64 / seconds,
        simulations: stats.simulations,
        seconds,
        bytes_per_entry: None,
    }
}

/// Raw generative-model speed: `steps` uniformly random legal steps from initial states,
/// restarting at terminal states.
pub fn measure_model_steps<M: Pomdp>(model: &M, steps: u64, seed: u64) -> Result<Throughput, ModelError> {
    let mut rng = rng::seeded(seed);
    let mut legal = Vec::with_capacity(model.num_actions());
    let start = std::time::Instant::now();
    let mut state = model.sample_initial_state(&mut rng)?;
    for _ in 0..steps {
        let action = model
            .sample_legal_action(&state, &mut rng, &mut legal)?
            .ok_or_else(|| ModelError::Sampling { what: "an action", reason: "a state has no legal action".into() })?;
        let step = model.step(&state, action, &mut rng)?;
        // An assignment in each branch: an `if` expression copies the state through one more
        // temporary, a noticeable part of a cheap model's step.
        if step.terminal {
            state = model.sample_initial_state(&mut rng)?;
        } else {
            state = step.state;
        }
    }
    let seconds = start.elapsed().as_secs_f64().max(1e-9);
    Ok(Throughput { simulations_per_second: 0.0, model_steps_per_second: steps as f64 / seconds, simulations: 0, seconds, bytes_per_entry: None })
}

/// Preferred-action look-ups per second (as rollouts ask for them), timed over `calls` states
/// visited by random legal walks from initial states.
pub fn measure_preferred_actions<M: Pomdp>(model: &M, calls: usize, seed: u64) -> Result<f64, ModelError> {
    let mut rng = rng::seeded(seed);
    let mut legal = Vec::with_capacity(model.num_actions());
    let mut states = Vec::with_capacity(calls);
    let mut state = model.sample_initial_state(&mut rng)?;
    while states.len() < calls {
        states.push(state.clone());
        let action = model
            .sample_legal_action(&state, &mut rng, &mut legal)?
            .ok_or_else(|| ModelError::Sampling { what: "an action", reason: "a state has no legal action".into() })?;
        let step = model.step(&state, action, &mut rng)?;
        state = if step.terminal { model.sample_initial_state(&mut rng)? } else { step.state };
    }
    // A first look-up outside the timing: a model may build its guide on first use.
    if let Some(first) = states.first() {
        model.preferred_actions(first, &mut legal)?;
    }
    let start = std::time::Instant::now();
    let mut chosen = 0usize;
    for s in &states {
        model.preferred_actions(s, &mut legal)?;
        chosen += legal.len();
    }
    let seconds = start.elapsed().as_secs_f64().max(1e-9);
    std::hint::black_box(chosen);
    Ok(calls as f64 / seconds)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::tiger::{Door, TigerObservation};

    #[test]
    fn problem_names() {
        assert!(matches!(Problem::parse("tiger"), Ok(Problem::Tiger(_))));
        assert!(matches!(Problem::parse("tag"), Ok(Problem::Tag(_))));
        match Problem::parse("rocksample-7-8") {
            Ok(Problem::RockSample(m)) => assert_eq!(m.num_rocks(), 8),
            _ => panic!("rocksample-7-8"),
        }
        match Problem::parse("uav:paper-five-obstacles#3") {
            Ok(Problem::Uav(m)) => assert_eq!(m.target_mean(), [5.0, 6.0, 0.15]),
            _ => panic!("uav"),
        }
        assert!(Problem::parse("rocksample-7").unwrap_err().problem.contains("rocksample-N-K"));
        assert!(Problem::parse("uav:paper-five-obstacles#x").unwrap_err().problem.contains("target number"));
        assert!(Problem::parse("chess").unwrap_err().problem.contains("unknown problem"));
        assert!(Problem::parse("uav:/no/such/file.toml").unwrap_err().problem.contains("cannot be read"));
    }

    fn settings(simulations: u64) -> SolverSettings {
        SolverSettings::new(Budget::simulations(simulations), 1, 0, 1000)
    }

    #[test]
    fn episodes_are_reproducible_with_a_simulation_budget() {
        let tiger = Tiger::new(TigerConfig::default()).unwrap();
        let a = run_solver_episode(SolverKind::Pomcp, &tiger, &settings(2000), 20, 5).unwrap();
        let b = run_solver_episode(SolverKind::Pomcp, &tiger, &settings(2000), 20, 5).unwrap();
        assert_eq!((a.discounted_return, a.steps, a.simulations), (b.discounted_return, b.steps, b.simulations));
        assert_eq!(a.steps, 20, "Tiger never ends: the episode runs to the step limit");
        assert!(!a.terminal);
    }

    /// The smart prior is in units of the model's reward range: on RockSample (rewards ±10,
    /// leaf values near 20) an absolute prior value of 1 made ABT's preferred actions look worse
    /// than every other, and it wandered without sampling or exiting (return 0).
    #[test]
    fn abt_with_smart_knowledge_solves_rocksample_as_well_as_without() {
        let model = RockSample::new(RockSampleConfig::new(7, 8)).unwrap();
        let mut smart = settings(1000);
        Knowledge::Smart.apply(&mut smart);
        let mean = |s: &SolverSettings| (0..3).map(|seed| run_solver_episode(SolverKind::Abt, &model, s, 200, seed).unwrap().discounted_return).sum::<f64>() / 3.0;
        let (legal, smart) = (mean(&settings(1000)), mean(&smart));
        assert!(smart > 0.7 * legal && smart > 8.0, "smart {smart}, legal {legal}");
    }

    /// The smart prior a preferred action of the UAV problem starts with is one reward range,
    /// 300 − (−70) = 370, over 10 virtual visits, for both solvers (an absolute 1 before).
    #[test]
    fn the_smart_prior_is_in_the_uav_models_reward_units() {
        let Ok(Problem::Uav(model)) = Problem::parse("uav:paper-five-obstacles#3") else { panic!("uav") };
        assert_eq!(model.reward_range(), (-70.0, 300.0));
        let choices = SolverChoices { budget: Some(Budget::simulations(1)), knowledge: Some(Knowledge::Smart), ..SolverChoices::default() };
        let settings = choices.settings(Some(model.scenario())).unwrap();
        for kind in [SolverKind::Pomcp, SolverKind::Abt] {
            let plan = AnySolver::new(kind, &model, &settings).unwrap().plan().unwrap();
            // The one simulation visits one action; the preferred ones it left hold their prior.
            let priors: Vec<_> = plan.stats.actions.iter().filter(|a| a.visits == 10).collect();
            assert!(!priors.is_empty() && priors.iter().all(|a| a.value == 370.0), "{kind:?}: {:?}", plan.stats.actions);
        }
    }

    /// On the UAV problem (rewards from −70 to 300, returns over 200 for the four-obstacle
    /// scenario's target) the smart prior, an optimistic start of one reward range, finds the
    /// target in most missions and keeps most of the return the scenario's own settings
    /// (preferred rollouts, no prior) reach. A mis-scaled prior loses both: with an absolute
    /// prior value of 1 both solvers hovered to the step limit (return −55.9 on every seed). The
    /// paper's odometry model keeps the test about the prior: at this small budget the drift
    /// model's missions collide on some seeds with either knowledge.
    #[test]
    fn smart_knowledge_flies_the_uav_problem_as_well_as_its_scenario_settings() {
        let mut sc = Scenario::from_toml(scenario::builtin("paper-four-obstacles-tags").unwrap(), "paper-four-obstacles-tags").unwrap();
        sc.planner.odometry_model = scenario::OdometryModel::Independent;
        let model = UavModel::new(&sc, 0).unwrap();
        let default = SolverChoices { budget: Some(Budget::simulations(1000)), ..SolverChoices::default() };
        let smart = SolverChoices { knowledge: Some(Knowledge::Smart), ..default };
        // Twelve seeds: at 1000 simulations one mission in eight or so collides or hesitates
        // before the gap with either knowledge (40 seeds: 4-7 collisions each), so three seeds'
        // mean moved by 100 with the seed set.
        let seeds = 0..12u64;
        for kind in [SolverKind::Pomcp, SolverKind::Abt] {
            let fly = |c: &SolverChoices| -> Vec<EpisodeResult> {
                let s = c.settings(Some(model.scenario())).unwrap();
                seeds.clone().map(|seed| run_solver_episode(kind, &model, &s, 60, seed).unwrap()).collect()
            };
            let mean = |r: &[EpisodeResult]| r.iter().map(|e| e.discounted_return).sum::<f64>() / r.len() as f64;
            let (default, smart) = (fly(&default), fly(&smart));
            // Detected: terminal with the detection's 300 in the return (a collision's is negative).
            let detected = smart.iter().filter(|e| e.terminal && e.discounted_return > 0.0).count();
            assert!(detected >= 9, "{kind:?}: smart detected the target in {detected} of 12");
            assert!(mean(&smart) > 0.6 * mean(&default), "{kind:?}: smart {}, default {}", mean(&smart), mean(&default));
        }
    }

    #[test]
    fn abt_episodes_are_reproducible_and_throughput_is_measured() {
        let tiger = Tiger::new(TigerConfig::default()).unwrap();
        let a = run_solver_episode(SolverKind::Abt, &tiger, &settings(1000), 8, 5).unwrap();
        let b = run_solver_episode(SolverKind::Abt, &tiger, &settings(1000), 8, 5).unwrap();
        assert_eq!((a.discounted_return, a.steps, a.simulations), (b.discounted_return, b.steps, b.simulations));
        assert_eq!(a.simulations, 1000 * a.steps as u64);
        let t = measure_search(SolverKind::Abt, &tiger, &settings(1000), Duration::from_millis(20)).unwrap();
        assert!(t.simulations > 0 && t.simulations_per_second > 0.0);
        assert!(t.bytes_per_entry.is_some(), "ABT reports its policy's memory");
        let t = measure_search(SolverKind::Pomcp, &tiger, &settings(1000), Duration::from_millis(20)).unwrap();
        assert!(t.simulations > 0 && t.bytes_per_entry.is_none());
    }

    #[test]
    fn terminal_problems_stop() {
        let m = match Problem::parse("rocksample-7-8").unwrap() {
            Problem::RockSample(m) => m,
            _ => unreachable!(),
        };
        let r = run_solver_episode(SolverKind::Pomcp, &m, &settings(3000), 200, 1).unwrap();
        // With a few thousand simulations a step POMCP samples and exits well within 200 steps.
        assert!(r.terminal && r.steps < 100, "{r:?}");
        assert!(r.discounted_return > 5.0, "{r:?}");
        assert!(r.model_steps > r.simulations);
    }

    /// The doors Tiger's agent opened with as many hearings of either door since the last
    /// opening (at the uniform belief, where opening is worth −45 against listening's −1).
    fn blind_openings(history: &EpisodeHistory<Door, TigerObservation>) -> usize {
        let mut net = 0i32;
        let mut blind = 0;
        for observation in &history.observations {
            match observation {
                TigerObservation::HeardLeft => net -= 1,
                TigerObservation::HeardRight => net += 1,
                TigerObservation::Nothing => {
                    blind += usize::from(net == 0);
                    net = 0;
                }
            }
        }
        blind
    }

    /// The classic Tiger's known policy (listen until two more hearings agree than disagree,
    /// then open the other door) earns 3.993 per cycle of 3.685 steps on average: 107 over 100
    /// steps undiscounted, 19.37 discounted at γ = 0.95 (the optimal value). Random rollouts'
    /// returns spread over hundreds, so the UCB1 constant must be of the returns' scale,
    /// (r_max − r_min)/(1 − γ) = 2200: with the default, one reward range (110), both solvers
    /// opened about five doors blindly in 100 steps and lost about 200 (1000 simulations, seeds 0–4).
    #[test]
    fn both_solvers_find_the_tiger_policy_with_c_at_the_return_range() {
        let tiger = Tiger::new(TigerConfig::default()).unwrap();
        for kind in [SolverKind::Pomcp, SolverKind::Abt] {
            let (mut total, mut blind) = (0.0, 0);
            for seed in 0..5 {
                let s = SolverSettings { exploration: Some(2200.0), ..SolverSettings::new(Budget::simulations(1000), 1, seed, 1000) };
                let (result, history) = record_episode(kind, &tiger, &s, 100, seed).unwrap();
                total += result.undiscounted_return;
                blind += blind_openings(&history);
            }
            // Measured: POMCP 78.2 a episode, ABT 95.8; no blind opening.
            assert_eq!(blind, 0, "{kind:?} opened doors at the uniform belief");
            assert!(total > 0.0, "{kind:?}: {} a episode, the known policy 107", total / 5.0);
        }
    }
}

