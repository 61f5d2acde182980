//! The shell POMCP and ABT share around their search trees: the model, the configuration, the
//! root belief, one tree per thread and the solver's own generator, with construction, budgets,
//! root statistics and (root-parallel) planning. A solver is this shell over its [`Search`]:
//! [`super::Pomcp`] is `Solver<M, PomcpSearch>`, [`super::Abt`] is `Solver<M, AbtSearch>`;
//! what differs (following an observation, revising after a change) is implemented on those.

use std::fmt::Debug;
use std::time::Instant;

use crate::belief::ParticleBelief;
use crate::pomdp::{ActionId, Pomdp};
use crate::rng::Rng;

use super::SolverError;
use super::search::{self, ActionStats, Budget, BudgetClock, Counters, Plan};

/// The settings every tree search has (the rest of a configuration is its own).
pub trait SearchConfig: Copy + Debug {
    fn budget(&self) -> Budget;
    fn set_budget(&mut self, budget: Budget);
    fn seed(&self) -> u64;
    fn threads(&self) -> usize;
    fn initial_particles(&self) -> usize;
}

/// Implements [`SearchConfig`] for a configuration with the fields `budget`, `seed`, `threads`
/// and `initial_particles`.
macro_rules! search_config {
    ($config:ty) => {
        impl $crate::solvers::solver::SearchConfig for $config {
            fn budget(&self) -> $crate::solvers::Budget {
                self.budget
            }
            fn set_budget(&mut self, budget: $crate::solvers::Budget) {
                self.budget = budget;
            }
            fn seed(&self) -> u64 {
                self.seed
            }
            fn threads(&self) -> usize {
                self.threads
            }
            fn initial_particles(&self) -> usize {
                self.initial_particles
            }
        }
    };
}
pub(crate) use search_config;

/// One thread's search tree over states `S` and observations `O`, with parameters `P`.
pub trait SearchTree<S, O, P> {
    fn new(rng: Rng, num_actions: usize) -> Self;

    /// Forgets everything: a fresh root.
    fn reset(&mut self);

    /// Searches from the root with states drawn from `belief` until `clock` stops it.
    fn search<M: Pomdp<State = S, Observation = O>>(&mut self, model: &M, params: &P, belief: &[S], clock: BudgetClock) -> Result<Counters, SolverError>;

    /// Episodes through the current root.
    fn root_visits(&self) -> u64;

    /// The root's actions as (action, visits, value).
    fn root_stats(&self) -> Vec<(ActionId, u64, f64)>;

    /// Belief (history) nodes and action nodes stored.
    fn sizes(&self) -> (usize, usize);
}

/// A tree search: its configuration, the parameters resolved from it, and its tree.
pub trait Search: Debug {
    type Config: SearchConfig;
    type Params: Debug + Sync;
    type Tree<S: Clone, O: Clone + Eq>: SearchTree<S, O, Self::Params>;

    /// Checks `config` against `model` and resolves its defaults.
    fn resolve<M: Pomdp>(model: &M, config: &Self::Config) -> Result<Self::Params, SolverError>;

    /// The UCB1 exploration constant of resolved parameters.
    fn exploration(params: &Self::Params) -> f64;

    /// The number of steps an episode may take below the root.
    fn horizon(params: &Self::Params) -> usize;
}

/// The trees of a solver over model `M` with search `K`.
pub type Trees<M, K> = Vec<<K as Search>::Tree<<M as Pomdp>::State, <M as Pomdp>::Observation>>;

/// An on-line tree solver: owns the model, the root belief and one tree per thread.
pub struct Solver<M: Pomdp, K: Search> {
    pub(super) model: M,
    pub(super) config: K::Config,
    pub(super) params: K::Params,
    pub(super) belief: ParticleBelief<M::State>,
    pub(super) trees: Trees<M, K>,
    pub(super) rng: Rng,
}

impl<M: Pomdp + Debug, K: Search> Debug for Solver<M, K> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solver")
            .field("model", &self.model)
            .field("config", &self.config)
            .field("root_particles", &self.belief.len())
            .field("root_visits", &self.root_visits())
            .finish_non_exhaustive()
    }
}

impl<M: Pomdp, K: Search> Solver<M, K> {
    /// A solver whose root belief is `config.initial_particles` samples of the model's b₀.
    pub fn new(model: M, config: K::Config) -> Result<Self, SolverError> {
        let (belief, rng) = search::initial_belief(&model, config.initial_particles(), config.seed())?;
        Self::build(model, config, belief, rng)
    }

    /// A solver whose root belief is `belief`.
    pub fn with_belief(model: M, config: K::Config, belief: ParticleBelief<M::State>) -> Result<Self, SolverError> {
        let rng = search::solver_rng(config.seed());
        Self::build(model, config, belief, rng)
    }

    fn build(model: M, config: K::Config, belief: ParticleBelief<M::State>, rng: Rng) -> Result<Self, SolverError> {
        let params = K::resolve(&model, &config)?;
        search::require_particles(&belief, "the initial belief")?;
        let num_actions = model.num_actions();
        let trees = search::thread_rngs(config.seed(), config.threads()).map(|rng| K::Tree::new(rng, num_actions)).collect();
        Ok(Self { model, config, params, belief, trees, rng })
    }

    pub fn model(&self) -> &M {
        &self.model
    }

    pub fn config(&self) -> &K::Config {
        &self.config
    }

    /// The root belief (the particles episodes start from).
    pub fn belief(&self) -> &ParticleBelief<M::State> {
        &self.belief
    }

    /// The UCB1 exploration constant in use.
    pub fn exploration(&self) -> f64 {
        K::exploration(&self.params)
    }

    /// The number of steps an episode may take below the root.
    pub fn horizon(&self) -> usize {
        K::horizon(&self.params)
    }

    /// Changes the budget of later plans.
    pub fn set_budget(&mut self, budget: Budget) -> Result<(), SolverError> {
        budget.validate()?;
        self.config.set_budget(budget);
        Ok(())
    }

    /// Forgets the trees and restarts from `belief`.
    pub fn reset(&mut self, belief: ParticleBelief<M::State>) -> Result<(), SolverError> {
        search::require_particles(&belief, "the belief")?;
        self.belief = belief;
        self.trees.iter_mut().for_each(SearchTree::reset);
        Ok(())
    }

    /// The root's particles become `belief`, the trees kept (episodes start from the root's
    /// particles, so the search goes on from them).
    pub fn refine_belief(&mut self, belief: ParticleBelief<M::State>) -> Result<(), SolverError> {
        search::require_particles(&belief, "the refined belief")?;
        self.belief = belief;
        Ok(())
    }

    /// Episodes through the current root over all threads (what it accumulated so far).
    pub fn root_visits(&self) -> u64 {
        self.trees.iter().map(SearchTree::root_visits).sum()
    }

    /// The current root's actions, merged over threads (visits summed, values
    /// visit-weighted), in increasing action order.
    pub fn root_actions(&self) -> Vec<ActionStats> {
        search::merge_root_actions(self.model.num_actions(), self.trees.iter().flat_map(SearchTree::root_stats))
    }

    /// The value of the current root: the highest Q-value among its visited actions.
    pub fn root_value(&self) -> Option<f64> {
        self.root_actions().iter().filter(|a| a.visits > 0).map(|a| a.value).reduce(f64::max)
    }

    /// `plan` for models that cannot be shared between threads: needs `threads == 1`.
    pub fn plan_single_threaded(&mut self) -> Result<Plan, SolverError> {
        if self.trees.len() != 1 {
            return Err(SolverError::InvalidConfig("plan_single_threaded needs threads = 1 (use plan with a Sync model)".into()));
        }
        let start = Instant::now();
        let budget = self.config.budget();
        let clock = BudgetClock::new(start, budget.time, budget.simulations);
        let counters = self.trees[0].search(&self.model, &self.params, self.belief.particles(), clock)?;
        self.summarise(start, &[counters])
    }

    fn summarise(&self, start: Instant, counters: &[Counters]) -> Result<Plan, SolverError> {
        let (nodes, actions) = self.trees.iter().map(SearchTree::sizes).fold((0, 0), |(n, a), (tn, ta)| (n + tn, a + ta));
        search::summarise(start, counters, self.root_actions(), nodes, actions)
    }
}

impl<M, K: Search> Solver<M, K>
where
    M: Pomdp + Sync,
    M::State: Sync,
    K::Tree<M::State, M::Observation>: Send,
{
    /// Searches from the root belief within the budget and returns the action of highest value
    /// with the search statistics. With `threads > 1`, one tree per thread grows from the same
    /// belief (root parallelisation) and the roots are merged: visits summed, values
    /// visit-weighted. The simulation budget is split between threads.
    pub fn plan(&mut self) -> Result<Plan, SolverError> {
        if self.trees.len() == 1 {
            return self.plan_single_threaded();
        }
        let start = Instant::now();
        let threads = self.trees.len();
        let (model, params, belief, budget) = (&self.model, &self.params, self.belief.particles(), self.config.budget());
        let clock = |t| BudgetClock::new(start, budget.time, budget.simulations_for_thread(t, threads));
        let results = search::run_parallel(&mut self.trees, |t, tree| tree.search(model, params, belief, clock(t)));
        let counters = results.into_iter().collect::<Result<Vec<_>, _>>()?;
        self.summarise(start, &counters)
    }
}
