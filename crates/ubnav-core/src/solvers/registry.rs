//! The one registration of the on-line solvers. Everything that lets a user choose a solver
//! derives from the `solvers!` list below: the names the mission runtime, the evaluations, the
//! Python binding and its type stubs, and the command line accept ([`SolverKind`]), what each
//! solver is, its defaults for the choices [`SolverSettings`] leaves open, and [`AnySolver`],
//! whichever was chosen.
//!
//! Adding a solver: implement it (a [`super::Solver`] over its own search, or any type with
//! `new(model, config)` and the inherent methods [`OnlineSolver`] and [`AdaptiveSolver`] name),
//! implement [`FromSettings`] for its configuration, and add one line to `solvers!`.

use crate::changes::ChangeableModel;
use crate::belief::ParticleBelief;
use crate::pomdp::{ActionId, Pomdp};

use super::{
    Abt, AbtConfig, AdaptiveSolver, Budget, ChangeHandling, DepthRule, OnlineSolver, Plan, Pomcp, PomcpConfig, Prior, Reinvigoration,
    RolloutPolicy, SolverError, UpdateReport,
};

/// What the scenario file, the command line and the benchmark runner choose for a solver,
/// whichever it is. A solver's configuration is its defaults with these applied; `None` leaves
/// the choice to the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    pub budget: Budget,
    pub threads: usize,
    pub seed: u64,
    /// The particles of the initial belief.
    pub initial_particles: usize,
    pub rollout: RolloutPolicy,
    /// The virtual visits and value of the model's preferred actions in new tree nodes.
    pub preferred_prior: Option<Prior>,
    /// Whether new leaves are valued by the model's heuristic instead of a rollout.
    pub use_heuristic: Option<bool>,
    /// The UCB1 exploration constant.
    pub exploration: Option<f64>,
    pub reinvigoration: Option<Reinvigoration>,
    /// What a solver that keeps its policy across model changes does with it at a change.
    pub on_change: Option<ChangeHandling>,
    /// The most steps a simulation goes below the root, on top of the solver's accuracy rule.
    pub max_depth: Option<usize>,
}

impl SolverSettings {
    /// The settings with the given budget, threads, seed and initial particles, uniform
    /// rollouts, no priors, and every other choice left to the solver.
    pub fn new(budget: Budget, threads: usize, seed: u64, initial_particles: usize) -> Self {
        Self {
            budget,
            threads,
            seed,
            initial_particles,
            rollout: RolloutPolicy::Uniform,
            preferred_prior: None,
            use_heuristic: None,
            exploration: None,
            reinvigoration: None,
            on_change: None,
            max_depth: None,
        }
    }
}

/// A solver configuration built from [`SolverSettings`].
pub trait FromSettings: Default {
    fn from_settings(s: &SolverSettings) -> Self;

    /// Whether new leaves are valued by the model's heuristic when the settings leave it open.
    fn heuristic_leaves_by_default() -> bool;
}

/// Implements [`FromSettings`] for a tree solver's configuration: the fields every one has,
/// plus `config_field: settings_field` pairs of optional settings of its own.
macro_rules! from_settings {
    ($config:ty { $($field:ident: $setting:ident),* }) => {
        impl FromSettings for $config {
            fn from_settings(s: &SolverSettings) -> Self {
                let d = Self::default();
                Self {
                    budget: s.budget,
                    threads: s.threads,
                    seed: s.seed,
                    initial_particles: s.initial_particles,
                    rollout: s.rollout,
                    preferred_prior: s.preferred_prior,
                    use_heuristic: s.use_heuristic.unwrap_or(d.use_heuristic),
                    exploration: s.exploration.or(d.exploration),
                    reinvigoration: s.reinvigoration.unwrap_or(d.reinvigoration),
                    depth: DepthRule { max_depth: s.max_depth.or(d.depth.max_depth), ..d.depth },
                    $($field: s.$setting.unwrap_or(d.$field),)*
                    ..d
                }
            }

            fn heuristic_leaves_by_default() -> bool {
                Self::default().use_heuristic
            }
        }
    };
}

from_settings!(PomcpConfig {});
from_settings!(AbtConfig { changes: on_change });

/// Generates, from one line per solver, [`SolverKind`], [`AnySolver`] and the solver's
/// [`OnlineSolver`] and [`AdaptiveSolver`] implementations (by its inherent methods of the same
/// names).
macro_rules! solvers {
    ($($kind:ident($config:ty): $name:literal, $summary:literal;)+) => {
        /// A registered solver.
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum SolverKind {
            $($kind),+
        }

        impl SolverKind {
            /// Every registered solver, in the order users see them.
            pub const ALL: &[SolverKind] = &[$(SolverKind::$kind),+];

            /// The name users choose it by.
            pub fn name(self) -> &'static str {
                match self {
                    $(SolverKind::$kind => $name),+
                }
            }

            /// One line on what it is.
            pub fn summary(self) -> &'static str {
                match self {
                    $(SolverKind::$kind => $summary),+
                }
            }

            /// Whether it values new leaves by the model's heuristic unless told otherwise.
            pub fn heuristic_leaves_by_default(self) -> bool {
                match self {
                    $(SolverKind::$kind => <$config as FromSettings>::heuristic_leaves_by_default()),+
                }
            }
        }

        /// One of the registered solvers over model `M`.
        #[derive(Debug)]
        pub enum AnySolver<M: Pomdp> {
            $($kind($kind<M>)),+
        }

        impl<M: Pomdp> AnySolver<M> {
            /// The solver `kind` over `model`, configured by `settings`.
            pub fn new(kind: SolverKind, model: M, settings: &SolverSettings) -> Result<Self, SolverError> {
                match kind {
                    $(SolverKind::$kind => Ok(AnySolver::$kind($kind::new(model, <$config as FromSettings>::from_settings(settings))?))),+
                }
            }

            pub fn kind(&self) -> SolverKind {
                match self {
                    $(AnySolver::$kind(_) => SolverKind::$kind),+
                }
            }
        }

        /// `$e` with `$s` bound to the solver `$this` holds.
        macro_rules! each_solver {
            ($this:expr, $s:ident => $e:expr) => {
                match $this {
                    $(AnySolver::$kind($s) => $e),+
                }
            };
        }
        online_solver!(AnySolver<M>, each_solver);
        $(online_solver!($kind<M>, the_solver);)+
    };
}

/// `$e` with `$s` bound to `$this`.
macro_rules! the_solver {
    ($this:expr, $s:ident => $e:expr) => {{
        let $s = $this;
        $e
    }};
}

/// Implements [`OnlineSolver`] and [`AdaptiveSolver`] for `$solver` by the inherent methods of
/// the same names of the solver `$dispatch!` binds.
macro_rules! online_solver {
    ($solver:ty, $dispatch:ident) => {
        impl<M> OnlineSolver for $solver
        where
            M: Pomdp + Sync,
            M::State: Send + Sync,
            M::Observation: Send + Sync,
        {
            type Model = M;

            fn model(&self) -> &M {
                $dispatch!(self, s => s.model())
            }

            fn plan(&mut self) -> Result<Plan, SolverError> {
                $dispatch!(self, s => s.plan())
            }

            fn update(&mut self, action: ActionId, observation: &M::Observation) -> Result<UpdateReport, SolverError> {
                $dispatch!(self, s => s.update(action, observation))
            }

            fn reset(&mut self, belief: ParticleBelief<M::State>) -> Result<(), SolverError> {
                $dispatch!(self, s => s.reset(belief))
            }

            fn refine_belief(&mut self, belief: ParticleBelief<M::State>) -> Result<(), SolverError> {
                $dispatch!(self, s => s.refine_belief(belief))
            }

            fn belief(&self) -> &ParticleBelief<M::State> {
                $dispatch!(self, s => s.belief())
            }

            fn set_budget(&mut self, budget: Budget) -> Result<(), SolverError> {
                $dispatch!(self, s => s.set_budget(budget))
            }
        }

        impl<M> AdaptiveSolver<M::Change> for $solver
        where
            M: ChangeableModel + Sync,
            M::State: Send + Sync,
            M::Observation: Send + Sync,
        {
            fn apply_change(&mut self, change: &M::Change) -> Result<(), SolverError> {
                // A solver may report what it revised (ABT does); the runtime needs only the success.
                $dispatch!(self, s => s.apply_change(change).map(drop))
            }
        }
    };
}

solvers! {
    Pomcp(PomcpConfig): "pomcp", "POMCP, Partially Observable Monte-Carlo Planning (Silver & Veness 2010): a new search tree from the current belief at every step";
    Abt(AbtConfig): "abt", "ABT, the Adaptive Belief Tree (Kurniawati & Yadav 2013): keeps its policy across steps and revises it when the model changes";
}

impl SolverKind {
    /// The names of every registered solver.
    pub fn names() -> Vec<&'static str> {
        Self::ALL.iter().map(|k| k.name()).collect()
    }

    /// The solver called `name`; the error lists the available ones.
    pub fn parse(name: &str) -> Result<Self, String> {
        Self::ALL.iter().copied().find(|k| k.name() == name).ok_or_else(|| format!("unknown solver `{name}`; available: {}", Self::names().join(", ")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solvers::test_models::Chain;

    #[test]
    fn names_parse_back_and_unknown_names_list_the_available_ones() {
        for &kind in SolverKind::ALL {
            assert_eq!(SolverKind::parse(kind.name()), Ok(kind));
        }
        assert_eq!(SolverKind::parse("despot"), Err("unknown solver `despot`; available: pomcp, abt".to_string()));
    }

    #[test]
    fn settings_left_open_keep_each_solvers_defaults() {
        let s = SolverSettings::new(Budget::simulations(50), 2, 7, 300);
        let pomcp = PomcpConfig::from_settings(&s);
        assert_eq!(pomcp, PomcpConfig { budget: Budget::simulations(50), threads: 2, seed: 7, initial_particles: 300, ..PomcpConfig::default() });
        let abt = AbtConfig::from_settings(&s);
        assert_eq!(abt, AbtConfig { budget: Budget::simulations(50), threads: 2, seed: 7, initial_particles: 300, ..AbtConfig::default() });
        assert!(!SolverKind::Pomcp.heuristic_leaves_by_default() && SolverKind::Abt.heuristic_leaves_by_default());
        let chosen = SolverSettings { use_heuristic: Some(false), on_change: Some(ChangeHandling::Reset), exploration: Some(3.0), ..s };
        let abt = AbtConfig::from_settings(&chosen);
        assert!(!abt.use_heuristic && abt.changes == ChangeHandling::Reset && abt.exploration == Some(3.0));
        let capped = SolverSettings { max_depth: Some(12), ..s };
        let rule = DepthRule { max_depth: Some(12), ..DepthRule::default() };
        assert_eq!((PomcpConfig::from_settings(&capped).depth, AbtConfig::from_settings(&capped).depth), (rule, rule));
        assert_eq!(rule.horizon(1.0), Ok(12));
    }

    #[test]
    fn any_solver_plans_as_the_solver_it_holds() {
        let settings = SolverSettings::new(Budget::simulations(200), 1, 5, 100);
        for &kind in SolverKind::ALL {
            let mut any = AnySolver::new(kind, Chain { actions: 3, last: Some(4), heuristic: false }, &settings).unwrap();
            assert_eq!(any.kind(), kind);
            let plan = OnlineSolver::plan(&mut any).unwrap();
            let direct = match kind {
                SolverKind::Pomcp => Pomcp::new(Chain { actions: 3, last: Some(4), heuristic: false }, PomcpConfig::from_settings(&settings)).unwrap().plan().unwrap(),
                SolverKind::Abt => Abt::new(Chain { actions: 3, last: Some(4), heuristic: false }, AbtConfig::from_settings(&settings)).unwrap().plan().unwrap(),
            };
            assert_eq!((plan.action, plan.stats.simulations), (direct.action, direct.stats.simulations), "{kind:?}");
        }
    }
}
