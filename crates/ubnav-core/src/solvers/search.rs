//! Pieces every Monte-Carlo tree solver shares (POMCP and ABT): the UCB1 rule, the rollout
//! policy, the search-depth rule, the planning budget and its cheap deadline check, observation
//! edges of arena trees, the statistics a plan reports and their merging over root-parallel
//! threads, belief reinvigoration after an update, and per-thread seed derivation.

use std::time::{Duration, Instant};

use crate::belief::ParticleBelief;
use crate::error::ModelError;
use crate::pomdp::{ActionId, Pomdp};

use crate::rng::{self, Rng, uniform_index};

use super::SolverError;

/// How much a call to `plan` may spend. At least one limit must be set; the search stops at
/// whichever is reached first. A plan always runs at least one simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// Wall-clock planning time.
    pub time: Option<Duration>,
    /// Number of simulations (over all threads: each thread runs its share).
    pub simulations: Option<u64>,
}

impl Budget {
    pub fn time(time: Duration) -> Self {
        Self { time: Some(time), simulations: None }
    }

    pub fn simulations(n: u64) -> Self {
        Self { time: None, simulations: Some(n) }
    }

    pub fn validate(&self) -> Result<(), SolverError> {
        match (self.time, self.simulations) {
            (None, None) => Err(SolverError::InvalidConfig("the budget needs a time or a simulation count".into())),
            (_, Some(0)) => Err(SolverError::InvalidConfig("a simulation budget must be positive".into())),
            _ => Ok(()),
        }
    }

    /// The simulation budget of thread `t` out of `threads`: the count split as evenly as possible.
    pub fn simulations_for_thread(&self, t: usize, threads: usize) -> Option<u64> {
        self.simulations.map(|n| {
            let (threads, t) = (threads as u64, t as u64);
            n / threads + u64::from(t < n % threads)
        })
    }
}

/// How often the clock is read during a timed search (the adaptive check interval aims at this).
const CHECK_PERIOD: Duration = Duration::from_micros(200);
const MAX_CHECK_INTERVAL: u64 = 1 << 14;

/// Decides when a search stops, reading the clock only every `interval` simulations, with
/// `interval` adapted to the measured simulation rate so that the clock is read about every
/// `CHECK_PERIOD` and the search ends within about that much of its deadline.
#[derive(Debug, Clone)]
pub struct BudgetClock {
    start: Instant,
    deadline: Option<Instant>,
    max_simulations: u64,
    next_check: u64,
}

impl BudgetClock {
    /// `simulations`: this thread's share of the simulation budget.
    pub fn new(start: Instant, time: Option<Duration>, simulations: Option<u64>) -> Self {
        Self {
            start,
            deadline: time.map(|t| start + t),
            max_simulations: simulations.unwrap_or(u64::MAX),
            next_check: 1,
        }
    }

    /// Whether the search must stop after `done` simulations.
    #[inline]
    pub fn should_stop(&mut self, done: u64) -> bool {
        if done >= self.max_simulations {
            return true;
        }
        if done < self.next_check {
            return false;
        }
        self.check_clock(done)
    }

    #[cold]
    #[inline(never)]
    fn check_clock(&mut self, done: u64) -> bool {
        let Some(deadline) = self.deadline else {
            self.next_check = u64::MAX;
            return false;
        };
        let now = Instant::now();
        if now >= deadline {
            return true;
        }
        let elapsed = now.duration_since(self.start).as_secs_f64();
        let per_simulation = elapsed / done as f64;
        // Never plan to overshoot: at most half the remaining time until the next look.
        let period = CHECK_PERIOD.as_secs_f64().min(0.5 * deadline.duration_since(now).as_secs_f64());
        let interval = if per_simulation > 0.0 { (period / per_simulation) as u64 } else { MAX_CHECK_INTERVAL };
        self.next_check = done + interval.clamp(1, MAX_CHECK_INTERVAL);
        false
    }

    pub fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }
}

/// How deep simulations go below the root: until `γ^d < ε` (the POMCP rule) and/or a fixed
/// maximum number of steps, whichever is shallower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthRule {
    pub epsilon: Option<f64>,
    pub max_depth: Option<usize>,
}

impl Default for DepthRule {
    fn default() -> Self {
        Self { epsilon: Some(0.01), max_depth: None }
    }
}

impl DepthRule {
    /// The number of steps a simulation may take from the root: the smallest `d` with
    /// `γ^d < ε`, capped by `max_depth`.
    pub fn horizon(&self, discount: f64) -> Result<usize, SolverError> {
        if !(discount > 0.0 && discount <= 1.0) {
            return Err(SolverError::InvalidConfig(format!("the discount {discount} is not in (0, 1]")));
        }
        let by_accuracy = match self.epsilon {
            Some(eps) if !(eps > 0.0 && eps < 1.0) => {
                return Err(SolverError::InvalidConfig(format!("the accuracy ε = {eps} is not in (0, 1)")));
            }
            Some(eps) if discount < 1.0 => {
                let mut d = (eps.ln() / discount.ln()).floor().max(0.0) as usize;
                // Correct the floating-point estimate to the exact smallest d with γ^d < ε.
                while d > 0 && discount.powi((d - 1) as i32) < eps {
                    d -= 1;
                }
                while discount.powi(d as i32) >= eps {
                    d += 1;
                }
                Some(d)
            }
            _ => None,
        };
        match (by_accuracy, self.max_depth) {
            (Some(a), Some(m)) => Ok(a.min(m)),
            (Some(a), None) => Ok(a),
            (None, Some(m)) => Ok(m),
            (None, None) => {
                Err(SolverError::InvalidConfig("with γ = 1 (or no ε) the search needs a maximum depth".into()))
            }
        }
    }
}

/// The UCB1 score `Q + c·sqrt(ln N / n)`; an unvisited child scores +∞.
#[inline]
pub fn ucb1(value: f64, visits: u32, ln_parent_visits: f64, c: f64) -> f64 {
    if visits == 0 { f64::INFINITY } else { value + c * (ln_parent_visits / f64::from(visits)).sqrt() }
}

/// The index of the child UCB1 picks among `children` (each read as `(value, visits)` by
/// `stats`): the first unvisited child if there is one, else the highest score (first on ties).
/// `None` for no children.
#[inline]
pub fn select_ucb1<T>(children: &[T], parent_visits: u32, c: f64, stats: impl Fn(&T) -> (f64, u32)) -> Option<usize> {
    if let Some(i) = children.iter().position(|ch| stats(ch).1 == 0) {
        return Some(i);
    }
    let ln_n = f64::from(parent_visits.max(1)).ln();
    let mut best = None;
    let mut best_score = f64::NEG_INFINITY;
    for (i, ch) in children.iter().enumerate() {
        let (value, visits) = stats(ch);
        let score = value + c * (ln_n / f64::from(visits)).sqrt();
        if score > best_score || best.is_none() {
            best = Some(i);
            best_score = score;
        }
    }
    best
}

/// Virtual statistics given to a model's preferred actions when a node is expanded (POMCP's
/// "preferred actions" knowledge): they start with `visits` visits of mean `value`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    pub visits: u32,
    pub value: f64,
}

/// The policy that estimates the value of a new leaf.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RolloutPolicy {
    /// Uniformly random legal actions.
    #[default]
    Uniform,
    /// Uniformly random among the model's preferred actions, or among the legal actions when
    /// the model prefers none.
    Preferred,
}

/// Reusable buffers so that the hot loop never allocates.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    pub legal: Vec<ActionId>,
    pub preferred: Vec<ActionId>,
}

impl Scratch {
    pub fn new(num_actions: usize) -> Self {
        Self { legal: Vec::with_capacity(num_actions), preferred: Vec::with_capacity(num_actions) }
    }
}

/// The outcome of a rollout: its discounted return (from the rollout's first state) and the
/// number of model steps it took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutOutcome {
    pub value: f64,
    pub steps: usize,
}

/// Rolls out `policy` from `state`, which is `depth` steps below the root, until a terminal
/// step, the horizon, or a state with no legal action.
#[inline]
pub fn rollout<M: Pomdp>(
    model: &M,
    policy: RolloutPolicy,
    state: M::State,
    depth: usize,
    horizon: usize,
    rng: &mut Rng,
    scratch: &mut Scratch,
) -> Result<RolloutOutcome, ModelError> {
    rollout_visiting(model, policy, state, depth, horizon, rng, scratch, |_| {})
}

/// [`rollout`], showing `visit` every state of it: the first and each one a step reaches.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn rollout_visiting<M: Pomdp>(
    model: &M,
    policy: RolloutPolicy,
    mut state: M::State,
    mut depth: usize,
    horizon: usize,
    rng: &mut Rng,
    scratch: &mut Scratch,
    mut visit: impl FnMut(&M::State),
) -> Result<RolloutOutcome, ModelError> {
    visit(&state);
    let gamma = model.discount();
    let mut value = 0.0;
    let mut weight = 1.0;
    let mut steps = 0;
    while depth < horizon {
        let action = match policy {
            RolloutPolicy::Uniform => model.sample_legal_action(&state, rng, &mut scratch.legal)?,
            RolloutPolicy::Preferred => {
                model.preferred_actions(&state, &mut scratch.preferred)?;
                if scratch.preferred.is_empty() {
                    model.sample_legal_action(&state, rng, &mut scratch.legal)?
                } else {
                    Some(scratch.preferred[uniform_index(rng, scratch.preferred.len())])
                }
            }
        };
        let Some(action) = action else { break };
        let step = model.step(&state, action, rng)?;
        steps += 1;
        value += weight * step.reward;
        visit(&step.state);
        if step.terminal {
            break;
        }
        weight *= gamma;
        state = step.state;
        depth += 1;
    }
    Ok(RolloutOutcome { value, steps })
}

/// Statistics of one root action after a plan.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ActionStats {
    pub action: ActionId,
    /// Visits (with any prior's virtual visits), summed over threads.
    pub visits: u64,
    /// Mean discounted return, visit-weighted over threads.
    pub value: f64,
}

/// What a plan did (serialised in mission records without its time, which they keep apart).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct PlanStats {
    pub simulations: u64,
    /// Generative-model steps (in the tree and in rollouts).
    pub model_steps: u64,
    /// History (belief) nodes in the tree(s) after the plan, over all threads.
    pub belief_nodes: usize,
    /// Action nodes in the tree(s) after the plan, over all threads.
    pub action_nodes: usize,
    /// Deepest tree node a simulation reached, below the root.
    pub max_tree_depth: usize,
    /// Deepest step a simulation reached, rollouts included.
    pub max_depth: usize,
    #[serde(skip)]
    pub elapsed: Duration,
    pub threads: usize,
    /// The root actions in increasing order of action index.
    #[serde(rename = "root_actions")]
    pub actions: Vec<ActionStats>,
}

impl PlanStats {
    pub fn simulations_per_second(&self) -> f64 {
        self.simulations as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }

    pub fn action(&self, action: ActionId) -> Option<&ActionStats> {
        self.actions.iter().find(|a| a.action == action)
    }
}

/// The answer of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub action: ActionId,
    pub stats: PlanStats,
}

/// What one search thread counted during a plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counters {
    pub simulations: u64,
    pub model_steps: u64,
    pub max_tree_depth: usize,
    pub max_depth: usize,
}

/// The plan of a root-parallel search: the best of the merged root `actions`, with the threads'
/// `counters` summed (depths: the deepest) and the trees' sizes.
pub(crate) fn summarise(start: Instant, counters: &[Counters], actions: Vec<ActionStats>, belief_nodes: usize, action_nodes: usize) -> Result<Plan, SolverError> {
    let action = best_action(&actions).ok_or(SolverError::NoLegalAction)?;
    let stats = PlanStats {
        simulations: counters.iter().map(|c| c.simulations).sum(),
        model_steps: counters.iter().map(|c| c.model_steps).sum(),
        belief_nodes,
        action_nodes,
        max_tree_depth: counters.iter().map(|c| c.max_tree_depth).max().unwrap_or(0),
        max_depth: counters.iter().map(|c| c.max_depth).max().unwrap_or(0),
        elapsed: start.elapsed(),
        threads: counters.len(),
        actions,
    };
    Ok(Plan { action, stats })
}

/// The action with the highest value among those visited (fewest-index on ties, more visits
/// first); `None` when no action was visited.
pub fn best_action(actions: &[ActionStats]) -> Option<ActionId> {
    actions
        .iter()
        .filter(|a| a.visits > 0)
        .fold(None::<&ActionStats>, |best, a| match best {
            Some(b) if b.value > a.value || (b.value == a.value && b.visits >= a.visits) => Some(b),
            _ => Some(a),
        })
        .map(|a| a.action)
}

/// The "no index" marker of the arena trees' `u32` links.
pub const NO_INDEX: u32 = u32::MAX;

/// An observation edge of an arena tree: the history node after an action node and
/// `observation`, and the next edge of the same action node (a singly linked list, `NO_INDEX`
/// at the end).
#[derive(Debug, Clone)]
pub struct Edge<O> {
    pub observation: O,
    pub child: u32,
    pub next: u32,
}

/// The child reached by `observation` in the edge list that starts at `head`.
#[inline]
pub fn find_edge<O: Eq>(edges: &[Edge<O>], head: u32, observation: &O) -> Option<u32> {
    let mut e = head;
    while e != NO_INDEX {
        let edge = &edges[e as usize];
        if edge.observation == *observation {
            return Some(edge.child);
        }
        e = edge.next;
    }
    None
}

/// [`find_edge`] that moves the edge found to the front of its list (`head` is the list's head,
/// updated), so that frequent observations are found after few comparisons: with many
/// observations per action (the UAV model's), the scan is most of a tree step's cost otherwise.
#[inline]
pub fn find_edge_to_front<O: Eq>(edges: &mut [Edge<O>], head: &mut u32, observation: &O) -> Option<u32> {
    let mut prev = NO_INDEX;
    let mut e = *head;
    while e != NO_INDEX {
        let edge = &edges[e as usize];
        if edge.observation == *observation {
            let child = edge.child;
            if prev != NO_INDEX {
                let next = edge.next;
                edges[prev as usize].next = next;
                edges[e as usize].next = *head;
                *head = e;
            }
            return Some(child);
        }
        prev = e;
        e = edge.next;
    }
    None
}

/// The root actions of root-parallel trees merged into one list in increasing action order:
/// visits summed, values visit-weighted. `roots` yields `(action, visits, value)` per tree and
/// action; an action listed by any tree is listed, even unvisited.
pub fn merge_root_actions(num_actions: usize, roots: impl IntoIterator<Item = (ActionId, u64, f64)>) -> Vec<ActionStats> {
    let mut sums = vec![(false, 0u64, 0.0f64); num_actions];
    for (action, visits, value) in roots {
        let s = &mut sums[action];
        s.0 = true;
        s.1 += visits;
        s.2 += value * visits as f64;
    }
    sums.iter()
        .enumerate()
        .filter(|(_, s)| s.0)
        .map(|(action, &(_, visits, sum))| ActionStats { action, visits, value: if visits > 0 { sum / visits as f64 } else { 0.0 } })
        .collect()
}

/// Runs `f(t, &mut items[t])` for every item, item 0 on the calling thread and the others on
/// scoped threads (root parallelisation); the results in item order. A panic in a thread is
/// resumed on the caller.
pub fn run_parallel<T: Send, R: Send>(items: &mut [T], f: impl Fn(usize, &mut T) -> R + Sync) -> Vec<R> {
    let Some((first, rest)) = items.split_first_mut() else { return Vec::new() };
    if rest.is_empty() {
        return vec![f(0, first)];
    }
    let f = &f;
    std::thread::scope(|scope| {
        let handles: Vec<_> = rest.iter_mut().enumerate().map(|(t, item)| scope.spawn(move || f(t + 1, item))).collect();
        let mut results = vec![f(0, first)];
        for handle in handles {
            results.push(handle.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)));
        }
        results
    })
}

/// How the belief is topped up after every update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reinvigoration {
    /// The new root belief is filled up to at least this many particles.
    pub min_particles: usize,
    /// Particles added after every update even when the tree gave `min_particles` or more.
    pub extra_particles: usize,
    /// Rejection sampling spends at most this many model steps per wanted particle.
    pub max_attempts_per_particle: usize,
}

impl Default for Reinvigoration {
    fn default() -> Self {
        Self { min_particles: 1000, extra_particles: 0, max_attempts_per_particle: 100 }
    }
}

/// How a solver rebuilt its belief after an update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct UpdateReport {
    /// Whether a search tree had already produced the (action, observation) child.
    pub node_in_tree: bool,
    /// Particles that reached that child during the search.
    pub reused: usize,
    /// Particles added by the model's local transforms.
    pub transformed: usize,
    /// Particles added by rejection sampling from the previous belief.
    pub rejection: usize,
    /// Particles drawn by importance resampling from the previous belief.
    pub importance: usize,
    /// The new belief's size.
    pub particles: usize,
}

/// Tops up `particles`, the states the search tree(s) produced for the new root after `action`
/// and `observation`, following `r`: local transforms of those particles first, then rejection
/// sampling from `previous` (the old root belief), then, only if still empty, importance
/// resampling with the model's likelihood. Counts go into `report`. An empty result is
/// [`SolverError::BeliefDepleted`].
#[allow(clippy::too_many_arguments)]
pub fn reinvigorate<M: Pomdp>(
    model: &M,
    previous: &ParticleBelief<M::State>,
    particles: &mut Vec<M::State>,
    action: ActionId,
    observation: &M::Observation,
    r: &Reinvigoration,
    rng: &mut Rng,
    report: &mut UpdateReport,
) -> Result<(), SolverError> {
    let target = r.min_particles.max(particles.len() + r.extra_particles).max(1);
    let wanted = target.saturating_sub(particles.len());
    // Local transforms of particles already consistent with (action, observation); give up
    // early on a model that offers none.
    if wanted > 0 && !particles.is_empty() {
        let mut tries = 0;
        while report.transformed < wanted && tries < 4 * wanted && !(tries >= 16 && report.transformed == 0) {
            tries += 1;
            let i = rng::index(rng, particles.len());
            if let Some(s) = model.local_transform(&particles[i], action, observation, rng)? {
                particles.push(s);
                report.transformed += 1;
            }
        }
    }
    let wanted = target.saturating_sub(particles.len());
    if wanted > 0 && r.max_attempts_per_particle > 0 {
        let attempts = wanted.saturating_mul(r.max_attempts_per_particle);
        match previous.update_by_rejection(model, action, observation, wanted, attempts, rng) {
            Ok((b, _)) => {
                report.rejection = b.len();
                particles.extend(b.into_particles());
            }
            Err(ModelError::EmptyBelief(_)) => {}
            Err(e) => return Err(e.into()),
        }
    }
    if particles.is_empty() {
        match previous.update_by_importance(model, action, observation, target, rng) {
            Ok((b, _)) => {
                report.importance = b.len();
                particles.extend(b.into_particles());
            }
            Err(ModelError::EmptyBelief(_) | ModelError::NoObservationLikelihood) => {}
            Err(e) => return Err(e.into()),
        }
    }
    if particles.is_empty() {
        return Err(SolverError::BeliefDepleted {
            action,
            reason: format!(
                "no successor of the {} particles matched the observation (rejection: at most {} \
                 attempts per particle; importance: no likelihood or all zero)",
                previous.len(),
                r.max_attempts_per_particle
            ),
        });
    }
    Ok(())
}

/// The most search threads (root-parallel trees) a solver runs: far beyond what any machine
/// gains from, low enough that a mistyped count is refused instead of spawning threads by the
/// thousand.
pub const MAX_THREADS: usize = 256;

/// Why `threads` is no thread count for a search, if it is not.
pub fn threads_problem(threads: usize) -> Option<String> {
    (!(1..=MAX_THREADS).contains(&threads)).then(|| format!("threads must be from 1 to {MAX_THREADS}, not {threads}"))
}

/// Validates what POMCP and ABT configure alike (budget, threads, action count, exploration
/// constant, prior, depth rule) and returns the exploration constant in use (default
/// `r_max − r_min` of the model's reward range) and the search horizon.
pub(crate) fn resolve_common<M: Pomdp>(
    model: &M,
    budget: &Budget,
    threads: usize,
    exploration: Option<f64>,
    prior: Option<Prior>,
    depth: &DepthRule,
) -> Result<(f64, usize), SolverError> {
    let invalid = |m: String| Err(SolverError::InvalidConfig(m));
    budget.validate()?;
    if let Some(problem) = threads_problem(threads) {
        return invalid(problem);
    }
    if model.num_actions() == 0 || model.num_actions() > u32::MAX as usize {
        return invalid(format!("cannot search over {} actions", model.num_actions()));
    }
    let (lo, hi) = model.reward_range();
    let exploration = exploration.unwrap_or(hi - lo);
    if !(exploration.is_finite() && exploration >= 0.0) {
        return invalid(format!("the exploration constant {exploration} is not a finite non-negative number"));
    }
    if let Some(prior) = prior
        && !prior.value.is_finite()
    {
        return invalid(format!("the prior value {} is not finite", prior.value));
    }
    Ok((exploration, depth.horizon(model.discount())?))
}

/// A solver's own random stream (belief updates, restarts), apart from its trees' streams.
pub(crate) fn solver_rng(seed: u64) -> Rng {
    rng::seeded(derive_seed(seed, u64::MAX))
}

/// `particles` samples of the model's initial belief, drawn from the solver's own stream, and
/// that stream.
pub(crate) fn initial_belief<M: Pomdp>(model: &M, particles: usize, seed: u64) -> Result<(ParticleBelief<M::State>, Rng), SolverError> {
    if let Some(problem) = crate::belief::particle_count_problem(particles) {
        return Err(SolverError::InvalidConfig(format!("initial_particles {problem}")));
    }
    let mut rng = solver_rng(seed);
    let belief = ParticleBelief::initial(model, particles, &mut rng)?;
    Ok((belief, rng))
}

/// One random stream per search thread, reproducible for a seed and thread count.
pub(crate) fn thread_rngs(seed: u64, threads: usize) -> impl Iterator<Item = Rng> {
    (0..threads).map(move |t| rng::seeded(derive_seed(seed, t as u64)))
}

/// Refuses a belief without particles: `what` names it in the error.
pub(crate) fn require_particles<S: Clone>(belief: &ParticleBelief<S>, what: &str) -> Result<(), SolverError> {
    if belief.is_empty() {
        return Err(SolverError::InvalidConfig(format!("{what} has no particles")));
    }
    Ok(())
}

/// An independent 64-bit seed for stream `stream` of a solver seeded with `seed` (SplitMix64
/// finaliser over both).
pub fn derive_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horizon_follows_the_accuracy_rule() {
        let rule = DepthRule { epsilon: Some(0.01), max_depth: None };
        // 0.95^89 = 0.01040 ≥ 0.01 > 0.95^90 = 0.00989.
        assert_eq!(rule.horizon(0.95).unwrap(), 90);
        assert_eq!(DepthRule { epsilon: Some(0.5), max_depth: None }.horizon(0.5).unwrap(), 2);
        assert_eq!(DepthRule { epsilon: Some(0.01), max_depth: Some(20) }.horizon(0.95).unwrap(), 20);
        assert_eq!(DepthRule { epsilon: Some(0.01), max_depth: Some(7) }.horizon(1.0).unwrap(), 7);
        assert!(DepthRule { epsilon: Some(0.01), max_depth: None }.horizon(1.0).is_err());
        assert!(DepthRule { epsilon: Some(0.0), max_depth: None }.horizon(0.9).is_err());
    }

    #[test]
    fn ucb1_prefers_unvisited_then_the_highest_bound() {
        // (value, visits); parent visits 10: ln 10 = 2.302585.
        let children = [(1.0, 5u32), (0.0, 1u32), (2.0, 4u32)];
        // Scores with c = 1: 1 + sqrt(2.3026/5) = 1.6786; 0 + sqrt(2.3026) = 1.5174;
        // 2 + sqrt(2.3026/4) = 2.7587.
        assert_eq!(select_ucb1(&children, 10, 1.0, |c| *c), Some(2));
        // With c = 3: 1 + 3·0.67860 = 3.0358; 3·1.51743 = 4.5523; 2 + 3·0.75870 = 4.2761.
        assert_eq!(select_ucb1(&children, 10, 3.0, |c| *c), Some(1));
        assert_eq!(select_ucb1(&[(5.0, 3u32), (0.0, 0u32)], 3, 1.0, |c| *c), Some(1));
        assert_eq!(select_ucb1::<(f64, u32)>(&[], 3, 1.0, |c| *c), None);
        assert!((ucb1(2.0, 4, 10f64.ln(), 1.0) - 2.758_7).abs() < 1e-4);
        assert_eq!(ucb1(2.0, 0, 1.0, 1.0), f64::INFINITY);
    }

    #[test]
    fn budget_splits_simulations_over_threads() {
        let b = Budget::simulations(10);
        assert_eq!((0..3).map(|t| b.simulations_for_thread(t, 3).unwrap()).collect::<Vec<_>>(), vec![4, 3, 3]);
        assert!(Budget { time: None, simulations: None }.validate().is_err());
        assert!(Budget::simulations(0).validate().is_err());
    }

    #[test]
    fn clock_stops_at_the_simulation_budget_and_the_deadline() {
        let mut clock = BudgetClock::new(Instant::now(), None, Some(3));
        assert!(!clock.should_stop(2));
        assert!(clock.should_stop(3));
        // The simulation budget stops a search long before a distant deadline.
        let mut clock = BudgetClock::new(Instant::now(), Some(Duration::from_secs(3600)), Some(3));
        assert!(!clock.should_stop(2));
        assert!(clock.should_stop(3));
        // A deadline alone stops the search, never before it has passed, and the clock is
        // looked at again within `MAX_CHECK_INTERVAL` simulations whatever the measured rate.
        let start = Instant::now();
        let mut clock = BudgetClock::new(start, Some(Duration::from_millis(5)), None);
        let mut n = 0;
        while !clock.should_stop(n) {
            assert!(clock.next_check <= n + MAX_CHECK_INTERVAL);
            n += 1;
        }
        assert!(start.elapsed() >= Duration::from_millis(5));
    }

    #[test]
    fn best_action_is_by_value_then_visits() {
        let a = |action, visits, value| ActionStats { action, visits, value };
        assert_eq!(best_action(&[a(0, 3, 1.0), a(1, 5, 2.0), a(2, 0, 9.0)]), Some(1));
        assert_eq!(best_action(&[a(0, 3, 2.0), a(1, 5, 2.0)]), Some(1));
        assert_eq!(best_action(&[a(0, 0, 2.0)]), None);
    }

    /// Action a gives reward a; actions 0..3 are legal, only action 2 preferred (when `prefer`).
    struct Steps {
        prefer: bool,
    }

    impl Pomdp for Steps {
        type State = u8;
        type Observation = u8;
        fn num_actions(&self) -> usize {
            4
        }
        fn discount(&self) -> f64 {
            0.5
        }
        fn reward_range(&self) -> (f64, f64) {
            (0.0, 3.0)
        }
        fn sample_initial_state(&self, _rng: &mut Rng) -> Result<u8, ModelError> {
            Ok(0)
        }
        fn step(&self, s: &u8, a: ActionId, _rng: &mut Rng) -> Result<crate::pomdp::Step<u8, u8>, ModelError> {
            Ok(crate::pomdp::Step { state: s + 1, observation: 0, reward: a as f64, terminal: *s == 9 })
        }
        fn legal_actions(&self, _s: &u8, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
            out.clear();
            out.extend(0..3);
            Ok(())
        }
        fn preferred_actions(&self, _s: &u8, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
            out.clear();
            if self.prefer {
                out.push(2);
            }
            Ok(())
        }
    }

    #[test]
    fn rollouts_follow_the_policy_depth_and_terminal_steps() {
        let mut rng = rng::seeded(1);
        let mut scratch = Scratch::new(4);
        let model = Steps { prefer: true };
        // Preferred: always action 2; from depth 1 to horizon 4: 2 + 2·0.5 + 2·0.25 = 3.5.
        let out = rollout(&model, RolloutPolicy::Preferred, 0, 1, 4, &mut rng, &mut scratch).unwrap();
        assert_eq!(out, RolloutOutcome { value: 3.5, steps: 3 });
        // The step from state 9 is terminal: it counts, nothing after it.
        let out = rollout(&model, RolloutPolicy::Preferred, 8, 0, 100, &mut rng, &mut scratch).unwrap();
        assert_eq!(out, RolloutOutcome { value: 2.0 + 2.0 * 0.5, steps: 2 });
        // No preference: uniform over the legal actions 0..3 (never the illegal 3).
        let model = Steps { prefer: false };
        let mut counts = [0; 4];
        for _ in 0..3000 {
            let out = rollout(&model, RolloutPolicy::Preferred, 0, 0, 1, &mut rng, &mut scratch).unwrap();
            counts[out.value as usize] += 1;
        }
        assert_eq!(counts[3], 0);
        assert!(counts[..3].iter().all(|&c| c > 900), "{counts:?}");
        let out = rollout(&model, RolloutPolicy::Uniform, 0, 5, 5, &mut rng, &mut scratch).unwrap();
        assert_eq!(out, RolloutOutcome { value: 0.0, steps: 0 });
    }

    #[test]
    fn a_visited_rollout_shows_every_state_it_reaches() {
        let (mut rng, mut scratch) = (rng::seeded(1), Scratch::new(4));
        let model = Steps { prefer: true };
        let mut seen = Vec::new();
        // From 6 at depth 0: steps to 7, 8, 9 and the terminal step from 9 to 10.
        let out = rollout_visiting(&model, RolloutPolicy::Preferred, 6, 0, 100, &mut rng, &mut scratch, |s| seen.push(*s)).unwrap();
        assert_eq!((out.steps, seen), (4, vec![6, 7, 8, 9, 10]));
        // At the horizon already: the first state only.
        let mut seen = Vec::new();
        rollout_visiting(&model, RolloutPolicy::Preferred, 6, 3, 3, &mut rng, &mut scratch, |s| seen.push(*s)).unwrap();
        assert_eq!(seen, vec![6]);
    }

    #[test]
    fn edges_are_found_and_moved_to_the_front() {
        // List 2 → 1 → 0 with observations 'c', 'b', 'a'.
        let mut edges: Vec<Edge<char>> = vec![
            Edge { observation: 'a', child: 10, next: NO_INDEX },
            Edge { observation: 'b', child: 11, next: 0 },
            Edge { observation: 'c', child: 12, next: 1 },
        ];
        let mut head = 2;
        assert_eq!(find_edge(&edges, head, &'a'), Some(10));
        assert_eq!(find_edge_to_front(&mut edges, &mut head, &'a'), Some(10));
        assert_eq!(head, 0);
        let order = |edges: &[Edge<char>], head: u32| {
            let mut out = Vec::new();
            let mut e = head;
            while e != NO_INDEX {
                out.push(edges[e as usize].observation);
                e = edges[e as usize].next;
            }
            out
        };
        assert_eq!(order(&edges, head), vec!['a', 'c', 'b']);
        assert_eq!(find_edge_to_front(&mut edges, &mut head, &'a'), Some(10));
        assert_eq!(find_edge_to_front(&mut edges, &mut head, &'z'), None);
        assert_eq!(order(&edges, head), vec!['a', 'c', 'b']);
        assert_eq!(find_edge_to_front(&mut edges, &mut head, &'b'), Some(11));
        assert_eq!(order(&edges, head), vec!['b', 'a', 'c']);
    }

    #[test]
    fn derived_seeds_differ() {
        let seeds: std::collections::HashSet<u64> = (0..100).map(|s| derive_seed(42, s)).collect();
        assert_eq!(seeds.len(), 100);
        assert_ne!(derive_seed(1, 0), derive_seed(2, 0));
    }
}
