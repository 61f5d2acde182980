//! POMCP: Partially Observable Monte-Carlo Planning (Silver & Veness 2010).
//!
//! UCT over action/observation histories with UCB1, rollouts at new leaves, and a particle
//! belief at the root made of the states that reached it during search. After the real action
//! and observation the matching child becomes the new root and keeps its subtree; the belief is
//! then reinvigorated (local transforms, else rejection sampling, else importance sampling) so
//! that it never empties silently.
//!
//! # Tree layout
//! The tree is an arena per search thread: `Vec`s of history nodes, action nodes and
//! observation edges linked by `u32` indices. The action children of a history node are
//! contiguous; the observation children of an action node form a singly linked list of edges
//! (contiguous again after every re-rooting, which compacts the kept subtree into fresh
//! buffers). A history node gets its action children only on its second visit (`expand_count`),
//! which is the paper's behaviour (the children created on the first visit are unused until the
//! second) without allocating them for the many leaves visited once. Particles are kept for
//! the root's children only (the nodes that can become the next root); the root's own belief is
//! held by the solver and shared by all threads.
//!
//! # Legal actions
//! A node's actions are the model's legal actions in the state that expanded it, so models
//! should make legality a function of what the agent knows (its history), as usual in POMDPs.
//! Uniform rollouts draw through [`Pomdp::sample_legal_action`]; a model that overrides it with
//! a cheap legality test (and marks `step` `#[inline(always)]`) saves most of a rollout's cost.
//!
//! # Threads and determinism
//! With `threads = T > 1`, T trees grow independently from the shared root belief (root
//! parallelisation), each with its own generator seeded from `(seed, t)`; the simulation budget
//! is split between them and their root statistics are merged (visits summed, values
//! visit-weighted). After an update every tree re-roots on its own child and the particles of
//! all the children are pooled into the new belief. The same seed, thread count and simulation
//! budget give the same plans, statistics and beliefs.

use crate::belief::ParticleBelief;
use crate::error::ModelError;
use crate::pomdp::{ActionId, Pomdp};
use crate::rng::{self, Rng};

use super::SolverError;
use super::search::{self, Budget, BudgetClock, Counters, DepthRule, Edge, Prior, RolloutPolicy, Scratch};
use super::solver::{Search, SearchTree, Solver, search_config};
pub use super::search::{Reinvigoration, UpdateReport};

/// POMCP's settings. `Default` gives the paper's: UCB1 with `c = r_max − r_min`, uniform random
/// rollouts, depth until `γ^d < 0.01`, expansion on the second visit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PomcpConfig {
    pub budget: Budget,
    /// The UCB1 exploration constant; `None`: `r_max − r_min` of the model's reward range.
    pub exploration: Option<f64>,
    pub depth: DepthRule,
    pub rollout: RolloutPolicy,
    /// At a new leaf, use the model's `heuristic_value` (when it gives one) instead of a rollout.
    pub use_heuristic: bool,
    /// Virtual visits and value for the model's preferred actions at expansion.
    pub preferred_prior: Option<Prior>,
    /// A history node gets its action children once it has been visited this often (≥ 1).
    pub expand_count: u32,
    /// Particles drawn from the model's initial belief by [`Pomcp::new`].
    pub initial_particles: usize,
    /// At most this many particles are kept per child of the root during a search.
    pub max_node_particles: usize,
    pub reinvigoration: Reinvigoration,
    /// Root-parallel search threads (each grows its own tree; the roots are merged).
    pub threads: usize,
    pub seed: u64,
}

impl Default for PomcpConfig {
    fn default() -> Self {
        Self {
            budget: Budget::simulations(10_000),
            exploration: None,
            depth: DepthRule::default(),
            rollout: RolloutPolicy::Uniform,
            use_heuristic: false,
            preferred_prior: None,
            expand_count: 1,
            initial_particles: 1000,
            max_node_particles: 100_000,
            reinvigoration: Reinvigoration::default(),
            threads: 1,
            seed: 0,
        }
    }
}

const NONE: u32 = search::NO_INDEX;
const ROOT: u32 = 0;

/// A history (belief) node.
#[derive(Debug, Clone, Copy, PartialEq)]
struct VNode {
    visits: u32,
    /// Index of the first action child, `NONE` while unexpanded.
    first_child: u32,
    num_children: u32,
    /// Slot in `particle_sets`, `NONE` when the node keeps no particles.
    particles: u32,
}

impl VNode {
    const FRESH: VNode = VNode { visits: 0, first_child: NONE, num_children: 0, particles: NONE };
}

/// An action node: the statistics of taking `action` after a history.
#[derive(Debug, Clone, Copy, PartialEq)]
struct QNode {
    value: f64,
    visits: u32,
    action: u32,
    /// Head of the list of observation edges, `NONE` when empty.
    first_edge: u32,
}

/// The settings of a search, resolved against the model.
#[derive(Debug, Clone, Copy, PartialEq)]
#[doc(hidden)]
pub struct Params {
    exploration: f64,
    discount: f64,
    horizon: usize,
    rollout: RolloutPolicy,
    use_heuristic: bool,
    prior: Option<Prior>,
    expand_count: u32,
    max_node_particles: usize,
}

/// One search tree with its own generator and scratch buffers. Aligned to two cache lines so
/// that the trees of different threads, stored side by side, never share a line (their `Vec`
/// lengths and generator state are written at every step).
#[derive(Debug, Clone)]
#[repr(align(128))]
#[doc(hidden)]
pub struct Tree<S, O> {
    vnodes: Vec<VNode>,
    qnodes: Vec<QNode>,
    edges: Vec<Edge<O>>,
    particle_sets: Vec<Vec<S>>,
    /// The buffers the next re-rooting compacts into (kept for their capacity).
    spare_vnodes: Vec<VNode>,
    spare_qnodes: Vec<QNode>,
    spare_edges: Vec<Edge<O>>,
    queue: Vec<u32>,
    /// The simulation's (history node, action node, reward) steps, for the backup.
    path: Vec<(u32, u32, f64)>,
    scratch: Scratch,
    rng: Rng,
}

impl<S: Clone, O: Clone + Eq> Tree<S, O> {
    fn children(&self, node: u32) -> &[QNode] {
        let v = self.vnodes[node as usize];
        if v.first_child == NONE {
            &[]
        } else {
            &self.qnodes[v.first_child as usize..(v.first_child + v.num_children) as usize]
        }
    }

    fn root_children(&self) -> &[QNode] {
        self.children(ROOT)
    }

    /// The action children of `node` for the tree actions of `state`, with the prior on the
    /// preferred ones.
    fn expand<M: Pomdp<State = S, Observation = O>>(
        &mut self,
        model: &M,
        p: &Params,
        node: u32,
        state: &S,
    ) -> Result<(), ModelError> {
        model.tree_actions(state, &mut self.scratch.legal)?;
        if p.prior.is_some() {
            model.preferred_actions(state, &mut self.scratch.preferred)?;
        }
        let first = self.qnodes.len() as u32;
        for &action in &self.scratch.legal {
            model.check_action(action)?;
            let (visits, value) = match p.prior {
                Some(prior) if self.scratch.preferred.contains(&action) => (prior.visits, prior.value),
                _ => (0, 0.0),
            };
            self.qnodes.push(QNode { value, visits, action: action as u32, first_edge: NONE });
        }
        let v = &mut self.vnodes[node as usize];
        v.first_child = first;
        v.num_children = self.scratch.legal.len() as u32;
        Ok(())
    }

    /// The action node UCB1 picks at an expanded node with children.
    #[inline]
    fn select(&self, node: u32, exploration: f64) -> u32 {
        let v = self.vnodes[node as usize];
        let children = &self.qnodes[v.first_child as usize..(v.first_child + v.num_children) as usize];
        let i = search::select_ucb1(children, v.visits, exploration, |q| (q.value, q.visits))
            .expect("select is only called on nodes with children");
        v.first_child + i as u32
    }

    fn find_child(&self, q: u32, observation: &O) -> Option<u32> {
        search::find_edge(&self.edges, self.qnodes[q as usize].first_edge, observation)
    }

    /// The history node after action node `q` and `observation`, created when new.
    #[inline]
    fn child(&mut self, q: u32, observation: O) -> u32 {
        let head = self.qnodes[q as usize].first_edge;
        if let Some(child) = search::find_edge(&self.edges, head, &observation) {
            return child;
        }
        let child = self.vnodes.len() as u32;
        self.vnodes.push(VNode::FRESH);
        let edge = self.edges.len() as u32;
        self.edges.push(Edge { observation, child, next: head });
        self.qnodes[q as usize].first_edge = edge;
        child
    }

    fn find_root_child(&self, action: ActionId, observation: &O) -> Option<u32> {
        let v = self.vnodes[ROOT as usize];
        if v.first_child == NONE {
            return None;
        }
        let i = self.root_children().iter().position(|q| q.action as usize == action)?;
        self.find_child(v.first_child + i as u32, observation)
    }

    #[inline]
    fn add_particle(&mut self, node: u32, state: &S, cap: usize) {
        let slot = self.vnodes[node as usize].particles;
        let set = if slot == NONE {
            self.vnodes[node as usize].particles = self.particle_sets.len() as u32;
            self.particle_sets.push(Vec::new());
            self.particle_sets.last_mut().expect("just pushed")
        } else {
            &mut self.particle_sets[slot as usize]
        };
        if set.len() < cap {
            set.push(state.clone());
        }
    }

    fn take_particles(&mut self, node: u32) -> Vec<S> {
        match self.vnodes[node as usize].particles {
            NONE => Vec::new(),
            slot => std::mem::take(&mut self.particle_sets[slot as usize]),
        }
    }

    /// Runs simulations from the root belief until the budget is spent.
    fn search<M: Pomdp<State = S, Observation = O>>(
        &mut self,
        model: &M,
        p: &Params,
        belief: &[S],
        mut clock: BudgetClock,
    ) -> Result<Counters, SolverError> {
        if belief.is_empty() {
            return Err(ModelError::EmptyBelief("the root belief has no particles".into()).into());
        }
        if self.vnodes[ROOT as usize].first_child == NONE {
            let state = belief[rng::index(&mut self.rng, belief.len())].clone();
            self.expand(model, p, ROOT, &state)?;
        }
        if self.vnodes[ROOT as usize].num_children == 0 {
            return Err(SolverError::NoLegalAction);
        }
        let mut counters = Counters::default();
        loop {
            self.simulate(model, p, belief, &mut counters)?;
            counters.simulations += 1;
            if clock.should_stop(counters.simulations) {
                break;
            }
        }
        Ok(counters)
    }

    /// One simulation: descend by UCB1 from a root particle, roll out at a new leaf, back up.
    #[inline]
    fn simulate<M: Pomdp<State = S, Observation = O>>(
        &mut self,
        model: &M,
        p: &Params,
        belief: &[S],
        counters: &mut Counters,
    ) -> Result<(), ModelError> {
        let mut state = belief[rng::uniform_index(&mut self.rng, belief.len())].clone();
        self.path.clear();
        let mut node = ROOT;
        let mut depth = 0;
        let mut leaf = NONE;
        let mut leaf_value = 0.0;
        let reached;
        loop {
            if depth >= p.horizon {
                leaf = node;
                reached = depth;
                break;
            }
            let v = self.vnodes[node as usize];
            if v.first_child == NONE {
                if v.visits < p.expand_count {
                    leaf = node;
                    if p.use_heuristic
                        && let Some(value) = model.heuristic_value(&state)?
                    {
                        leaf_value = value;
                        reached = depth;
                    } else {
                        let out = search::rollout(
                            model,
                            p.rollout,
                            state,
                            depth,
                            p.horizon,
                            &mut self.rng,
                            &mut self.scratch,
                        )?;
                        counters.model_steps += out.steps as u64;
                        leaf_value = out.value;
                        reached = depth + out.steps;
                    }
                    break;
                }
                self.expand(model, p, node, &state)?;
            }
            if self.vnodes[node as usize].num_children == 0 {
                leaf = node;
                reached = depth;
                break;
            }
            let q = self.select(node, p.exploration);
            let action = self.qnodes[q as usize].action as ActionId;
            let step = model.step(&state, action, &mut self.rng)?;
            counters.model_steps += 1;
            self.path.push((node, q, step.reward));
            depth += 1;
            if step.terminal {
                reached = depth;
                break;
            }
            let child = self.child(q, step.observation);
            if depth == 1 && p.max_node_particles > 0 {
                self.add_particle(child, &step.state, p.max_node_particles);
            }
            state = step.state;
            node = child;
        }
        counters.max_tree_depth = counters.max_tree_depth.max(depth);
        counters.max_depth = counters.max_depth.max(reached);
        self.backup(leaf, leaf_value, p.discount);
        Ok(())
    }

    /// Backs the return up the simulation's path: `G ← r + γG`, visits +1, incremental means.
    /// `leaf` (the node the simulation stopped at, `NONE` after a terminal step) is counted as
    /// visited.
    fn backup(&mut self, leaf: u32, leaf_value: f64, discount: f64) {
        if leaf != NONE {
            self.vnodes[leaf as usize].visits += 1;
        }
        let mut g = leaf_value;
        for &(node, q, reward) in self.path.iter().rev() {
            g = reward + discount * g;
            self.vnodes[node as usize].visits += 1;
            let qn = &mut self.qnodes[q as usize];
            qn.visits += 1;
            qn.value += (g - qn.value) / f64::from(qn.visits);
        }
    }

    /// Makes `new_root` the root, keeping its subtree (statistics included) and discarding the
    /// rest: the subtree is copied breadth-first into the spare buffers, which become the tree.
    fn reroot(&mut self, new_root: u32) {
        let mut vnodes = std::mem::take(&mut self.spare_vnodes);
        let mut qnodes = std::mem::take(&mut self.spare_qnodes);
        let mut edges = std::mem::take(&mut self.spare_edges);
        vnodes.clear();
        qnodes.clear();
        edges.clear();
        self.queue.clear();
        // Invariant: the new index of `queue[i]` is `i`.
        self.queue.push(new_root);
        vnodes.push(VNode { first_child: NONE, num_children: 0, particles: NONE, ..self.vnodes[new_root as usize] });
        let mut i = 0;
        while i < self.queue.len() {
            let old = self.vnodes[self.queue[i] as usize];
            if old.first_child != NONE {
                let first = qnodes.len() as u32;
                for k in 0..old.num_children {
                    let q = self.qnodes[(old.first_child + k) as usize];
                    let first_edge = if q.first_edge == NONE { NONE } else { edges.len() as u32 };
                    let mut e = q.first_edge;
                    while e != NONE {
                        let edge = &self.edges[e as usize];
                        let child = vnodes.len() as u32;
                        vnodes.push(VNode {
                            first_child: NONE,
                            num_children: 0,
                            particles: NONE,
                            ..self.vnodes[edge.child as usize]
                        });
                        self.queue.push(edge.child);
                        let next = if edge.next == NONE { NONE } else { edges.len() as u32 + 1 };
                        edges.push(Edge { observation: edge.observation.clone(), child, next });
                        e = edge.next;
                    }
                    qnodes.push(QNode { first_edge, ..q });
                }
                vnodes[i].first_child = first;
                vnodes[i].num_children = old.num_children;
            }
            i += 1;
        }
        self.spare_vnodes = std::mem::replace(&mut self.vnodes, vnodes);
        self.spare_qnodes = std::mem::replace(&mut self.qnodes, qnodes);
        self.spare_edges = std::mem::replace(&mut self.edges, edges);
        self.spare_edges.clear(); // drop the old observations now
        self.particle_sets.clear();
    }
}

/// The POMCP solver: owns the model, the root belief and one search tree per thread.
///
/// ```
/// # use ubnav_core::solvers::{Pomcp, PomcpConfig, Budget};
/// # fn demo<M: ubnav_core::Pomdp + Sync>(model: M, observe: impl Fn(usize) -> M::Observation)
/// # -> Result<(), ubnav_core::solvers::SolverError>
/// # where M::State: Send + Sync, M::Observation: Send {
/// let config = PomcpConfig { budget: Budget::simulations(20_000), seed: 7, ..PomcpConfig::default() };
/// let mut solver = Pomcp::new(model, config)?;
/// let plan = solver.plan()?;                  // plan.action, plan.stats
/// let observation = observe(plan.action);     // act in the world
/// solver.update(plan.action, &observation)?;  // the child becomes the root
/// # Ok(()) }
/// ```
pub type Pomcp<M> = Solver<M, PomcpSearch>;

impl<S: Clone, O: Clone + Eq> SearchTree<S, O, Params> for Tree<S, O> {
    fn new(rng: Rng, num_actions: usize) -> Self {
        Self {
            vnodes: vec![VNode::FRESH],
            qnodes: Vec::new(),
            edges: Vec::new(),
            particle_sets: Vec::new(),
            spare_vnodes: Vec::new(),
            spare_qnodes: Vec::new(),
            spare_edges: Vec::new(),
            queue: Vec::new(),
            path: Vec::with_capacity(64),
            scratch: Scratch::new(num_actions),
            rng,
        }
    }

    /// An empty tree (a fresh root).
    fn reset(&mut self) {
        self.vnodes.clear();
        self.vnodes.push(VNode::FRESH);
        self.qnodes.clear();
        self.edges.clear();
        self.particle_sets.clear();
    }

    fn search<M: Pomdp<State = S, Observation = O>>(&mut self, model: &M, params: &Params, belief: &[S], clock: BudgetClock) -> Result<Counters, SolverError> {
        Tree::search(self, model, params, belief, clock)
    }
    fn root_visits(&self) -> u64 {
        u64::from(self.vnodes[ROOT as usize].visits)
    }
    fn root_stats(&self) -> Vec<(ActionId, u64, f64)> {
        self.root_children().iter().map(|q| (q.action as ActionId, u64::from(q.visits), q.value)).collect()
    }
    fn sizes(&self) -> (usize, usize) {
        (self.vnodes.len(), self.qnodes.len())
    }
}

/// POMCP's search ([`Pomcp`] is the [`Solver`] over it).
#[derive(Debug)]
pub struct PomcpSearch;

impl Search for PomcpSearch {
    type Config = PomcpConfig;
    type Params = Params;
    type Tree<S: Clone, O: Clone + Eq> = Tree<S, O>;

    fn resolve<M: Pomdp>(model: &M, config: &PomcpConfig) -> Result<Params, SolverError> {
        let (exploration, prior, horizon) = search::resolve_common(model, &config.budget, config.threads, config.exploration, config.preferred_prior, &config.depth)?;
        if config.expand_count == 0 {
            return Err(SolverError::InvalidConfig("expand_count must be at least 1".into()));
        }
        Ok(Params {
            exploration,
            discount: model.discount(),
            horizon,
            rollout: config.rollout,
            use_heuristic: config.use_heuristic,
            prior,
            expand_count: config.expand_count,
            max_node_particles: config.max_node_particles,
        })
    }

    fn exploration(params: &Params) -> f64 {
        params.exploration
    }

    fn horizon(params: &Params) -> usize {
        params.horizon
    }
}

search_config!(PomcpConfig);

impl<M: crate::changes::ChangeableModel> Pomcp<M> {
    /// POMCP keeps no histories to revise: the model changes, the trees are discarded, and the
    /// search restarts from the particles the change leaves possible, remapped when the change
    /// redraws the hidden state (a new target prior), as ABT's are. When the change leaves no
    /// particle the old ones are kept, so that the belief never empties.
    pub fn apply_change(&mut self, change: &M::Change) -> Result<(), SolverError> {
        let impact = self.model.apply_change(change)?;
        let (kept, _, _) = crate::changes::changed_particles(&self.model, &impact, self.belief.particles(), &mut self.rng)?;
        let belief = if kept.is_empty() { self.belief.clone() } else { ParticleBelief::new(kept) };
        self.reset(belief)
    }
}

impl<M: Pomdp> Pomcp<M> {
    /// Follows the real `action` and `observation`: the matching child of the root becomes the
    /// new root (keeping its subtree and statistics), its particles become the belief, and the
    /// belief is reinvigorated (see [`Reinvigoration`]). An observation the search never
    /// produced starts a fresh tree whose belief is rebuilt from the previous one by rejection
    /// (or importance) sampling. When no consistent particle can be found the solver is left at
    /// its previous root and [`SolverError::BeliefDepleted`] is returned.
    pub fn update(&mut self, action: ActionId, observation: &M::Observation) -> Result<UpdateReport, SolverError> {
        self.model.check_action(action)?;
        let children: Vec<Option<u32>> = self.trees.iter().map(|t| t.find_root_child(action, observation)).collect();
        let mut particles = Vec::new();
        for (tree, child) in self.trees.iter_mut().zip(&children) {
            if let Some(child) = *child {
                let mut taken = tree.take_particles(child);
                if particles.is_empty() {
                    particles = taken;
                } else {
                    particles.append(&mut taken);
                }
            }
        }
        let mut report = UpdateReport {
            node_in_tree: children.iter().any(Option::is_some),
            reused: particles.len(),
            ..UpdateReport::default()
        };
        self.reinvigorate(&mut particles, action, observation, &mut report)?;
        report.particles = particles.len();
        for (tree, child) in self.trees.iter_mut().zip(&children) {
            match *child {
                Some(child) => tree.reroot(child),
                None => tree.reset(),
            }
        }
        self.belief = ParticleBelief::new(particles);
        Ok(report)
    }

    fn reinvigorate(
        &mut self,
        particles: &mut Vec<M::State>,
        action: ActionId,
        observation: &M::Observation,
        report: &mut UpdateReport,
    ) -> Result<(), SolverError> {
        let r = self.config.reinvigoration;
        search::reinvigorate(&self.model, &self.belief, particles, action, observation, &r, &mut self.rng, report)
    }
}

#[cfg(test)]
mod tests;
