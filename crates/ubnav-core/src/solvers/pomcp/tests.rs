use std::time::{Duration, Instant};

use super::*;
use crate::pomdp::Step;
use crate::solvers::Plan;
use crate::solvers::test_models::Chain;
use crate::solvers::search::ActionStats;

/// Tiger (Kaelbling et al. 1998), episodic: opening a door ends the episode. (In the repeating
/// version uniform random rollouts after the reset are so poor that POMCP prefers to listen
/// forever at practical budgets.)
#[derive(Debug, Clone, Copy, Default)]
struct Tiger {
    /// Offer local transforms (the identity, which is always consistent).
    transforms: bool,
    /// Prefer listening (for the prior test).
    prefer_listen: bool,
    /// Give the tree only the doors to open (for the tree-actions test).
    tree_opens_only: bool,
}

const LISTEN: ActionId = 0;
const OPEN_LEFT: ActionId = 1;
const OPEN_RIGHT: ActionId = 2;

impl Pomdp for Tiger {
    type State = bool; // tiger behind the left door
    type Observation = bool; // heard it on the left
    fn num_actions(&self) -> usize {
        3
    }
    fn discount(&self) -> f64 {
        0.95
    }
    fn reward_range(&self) -> (f64, f64) {
        (-100.0, 10.0)
    }
    fn sample_initial_state(&self, rng: &mut Rng) -> Result<bool, ModelError> {
        Ok(rng::uniform(rng) < 0.5)
    }
    fn step(&self, s: &bool, a: ActionId, rng: &mut Rng) -> Result<Step<bool, bool>, ModelError> {
        Ok(match a {
            LISTEN => {
                let heard_left = if rng::uniform(rng) < 0.85 { *s } else { !*s };
                Step { state: *s, observation: heard_left, reward: -1.0, terminal: false }
            }
            OPEN_LEFT | OPEN_RIGHT => {
                let correct = (a == OPEN_RIGHT) == *s;
                Step {
                    state: rng::uniform(rng) < 0.5,
                    observation: rng::uniform(rng) < 0.5,
                    reward: if correct { 10.0 } else { -100.0 },
                    terminal: true,
                }
            }
            _ => return Err(ModelError::InvalidAction { action: a, num_actions: 3 }),
        })
    }
    fn tree_actions(&self, _s: &bool, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        out.clear();
        out.extend(if self.tree_opens_only { &[OPEN_LEFT, OPEN_RIGHT][..] } else { &[LISTEN, OPEN_LEFT, OPEN_RIGHT][..] });
        Ok(())
    }
    fn preferred_actions(&self, _s: &bool, out: &mut Vec<ActionId>) -> Result<(), ModelError> {
        out.clear();
        if self.prefer_listen {
            out.push(LISTEN);
        }
        Ok(())
    }
    fn local_transform(&self, s: &bool, _a: ActionId, _o: &bool, _rng: &mut Rng) -> Result<Option<bool>, ModelError> {
        Ok(self.transforms.then_some(*s))
    }
    fn observation_probability(&self, s: &bool, a: ActionId, o: &bool) -> Result<Option<f64>, ModelError> {
        Ok(Some(if a == LISTEN { if s == o { 0.85 } else { 0.15 } } else { 0.5 }))
    }
}

fn config(simulations: u64, seed: u64) -> PomcpConfig {
    PomcpConfig { budget: Budget::simulations(simulations), seed, ..PomcpConfig::default() }
}

fn q(value: f64, visits: u32, action: u32) -> QNode {
    QNode { value, visits, action, first_edge: NONE }
}

fn fraction_left(b: &ParticleBelief<bool>) -> f64 {
    b.particles().iter().filter(|s| **s).count() as f64 / b.len() as f64
}

#[test]
fn ucb1_selection_on_a_hand_built_tree() {
    let mut tree: Tree<bool, bool> = Tree::new(rng::seeded(0), 3);
    tree.vnodes[0] = VNode { visits: 10, first_child: 0, num_children: 3, particles: NONE };
    tree.qnodes = vec![q(1.0, 5, 0), q(0.0, 1, 1), q(2.0, 4, 2)];
    // ln 10 = 2.302585. c = 1: 1 + sqrt(2.3026/5) = 1.679, 0 + sqrt(2.3026) = 1.517,
    // 2 + sqrt(2.3026/4) = 2.759 → action 2. c = 3: 3.036, 4.552, 4.276 → action 1.
    assert_eq!(tree.select(0, 1.0), 2);
    assert_eq!(tree.select(0, 3.0), 1);
    // An unvisited action goes first, whatever the others' values.
    tree.qnodes[0].visits = 0;
    assert_eq!(tree.select(0, 0.0), 0);
}

#[test]
fn backup_on_a_hand_built_path() {
    let mut tree: Tree<bool, bool> = Tree::new(rng::seeded(0), 2);
    // root —q0(a0)→ n1 —q2(a1)→ n2 (the leaf).
    tree.vnodes = vec![
        VNode { visits: 1, first_child: 0, num_children: 2, particles: NONE },
        VNode { visits: 0, first_child: 2, num_children: 1, particles: NONE },
        VNode::FRESH,
    ];
    tree.qnodes = vec![q(1.0, 1, 0), q(0.0, 0, 1), q(0.0, 0, 1)];
    tree.path = vec![(0, 0, 1.0), (1, 2, 2.0)];
    tree.backup(2, 3.0, 0.5);
    // G(q2) = 2 + 0.5·3 = 3.5; G(q0) = 1 + 0.5·3.5 = 2.75; mean of q0: (1 + 2.75)/2 = 1.875.
    assert_eq!(tree.qnodes[2], QNode { value: 3.5, visits: 1, action: 1, first_edge: NONE });
    assert_eq!((tree.qnodes[0].value, tree.qnodes[0].visits), (1.875, 2));
    assert_eq!(tree.qnodes[1].visits, 0);
    assert_eq!(tree.vnodes.iter().map(|v| v.visits).collect::<Vec<_>>(), vec![2, 1, 1]);
    // A terminal step: no leaf, the return is the reward.
    tree.path = vec![(0, 1, -4.0)];
    tree.backup(NONE, 0.0, 0.5);
    assert_eq!((tree.qnodes[1].value, tree.qnodes[1].visits), (-4.0, 1));
    assert_eq!(tree.vnodes[0].visits, 3);
}

#[test]
fn simulations_grow_the_tree_and_back_up_exact_returns() {
    // One action, reward 1 per step, γ = 0.5, horizon 3.
    let model = Chain { actions: 1, last: None, heuristic: false };
    let cfg = PomcpConfig { depth: DepthRule { epsilon: None, max_depth: Some(3) }, ..config(1, 0) };
    let mut solver = Pomcp::new(model, cfg).unwrap();
    let plan = solver.plan().unwrap();
    // Root step (1) + rollout from depth 1 to 3 (1 + 0.5): 1 + 0.5·1.5 = 1.75.
    assert_eq!(plan.stats.actions, vec![ActionStats { action: 0, visits: 1, value: 1.75 }]);
    assert_eq!((plan.stats.belief_nodes, plan.stats.action_nodes), (2, 1));
    assert_eq!((plan.stats.model_steps, plan.stats.max_tree_depth, plan.stats.max_depth), (3, 1, 3));
    // Second simulation expands the child (second visit) and rolls out below it.
    let plan = solver.plan().unwrap();
    assert_eq!(plan.stats.actions, vec![ActionStats { action: 0, visits: 2, value: 1.75 }]);
    assert_eq!((plan.stats.belief_nodes, plan.stats.action_nodes), (3, 2));
    assert_eq!((plan.stats.max_tree_depth, plan.stats.max_depth), (2, 3));
    let tree = &solver.trees[0];
    assert_eq!((tree.qnodes[1].value, tree.qnodes[1].visits), (1.5, 1));
    assert_eq!(tree.vnodes.iter().map(|v| v.visits).collect::<Vec<_>>(), vec![2, 2, 1]);
}

#[test]
fn heuristic_value_replaces_the_rollout_when_enabled() {
    let model = Chain { actions: 2, last: None, heuristic: true };
    let cfg = PomcpConfig { use_heuristic: true, ..config(1, 0) };
    let plan = Pomcp::new(model, cfg).unwrap().plan().unwrap();
    assert_eq!(plan.stats.actions[0], ActionStats { action: 0, visits: 1, value: 1.0 + 0.5 * 42.0 });
    assert_eq!(plan.stats.model_steps, 1);
    // Disabled: the heuristic is ignored.
    let plan = Pomcp::new(model, config(1, 0)).unwrap().plan().unwrap();
    assert!(plan.stats.actions[0].value < 2.0);
}

#[test]
fn preferred_actions_get_the_prior() {
    let model = Tiger { prefer_listen: true, ..Tiger::default() };
    // A value of 0.5 reward ranges: 55 on Tiger's range of 110.
    let cfg = PomcpConfig { preferred_prior: Some(Prior { visits: 10, value: 0.5 }), ..config(1, 3) };
    let plan = Pomcp::new(model, cfg).unwrap().plan().unwrap();
    // The one simulation goes to the first unvisited action (open left); listen keeps its prior.
    assert_eq!(plan.stats.action(LISTEN).unwrap(), &ActionStats { action: LISTEN, visits: 10, value: 55.0 });
    assert_eq!(plan.stats.action(OPEN_LEFT).unwrap().visits, 1);
    assert_eq!(plan.stats.action(OPEN_RIGHT).unwrap().visits, 0);
}

/// The tree tries only the model's tree actions: without listening, Tiger's best plan
/// (listen first) is out of reach and the search opens a door.
#[test]
fn the_tree_tries_only_the_tree_actions() {
    let model = Tiger { tree_opens_only: true, ..Tiger::default() };
    let plan = Pomcp::new(model, config(500, 3)).unwrap().plan().unwrap();
    assert!(plan.stats.action(LISTEN).is_none() && plan.action != LISTEN, "{plan:?}");
    assert_eq!(plan.stats.actions.iter().map(|a| a.visits).sum::<u64>(), 500);
    let plan = Pomcp::new(Tiger::default(), config(500, 3)).unwrap().plan().unwrap();
    assert_eq!(plan.action, LISTEN);
}

#[test]
fn default_exploration_and_depth_come_from_the_model() {
    let solver = Pomcp::new(Tiger::default(), config(1, 0)).unwrap();
    assert_eq!(solver.exploration(), 110.0);
    assert_eq!(solver.horizon(), 90);
    assert_eq!(solver.belief().len(), 1000);
}

#[test]
fn invalid_configurations_are_rejected() {
    let bad = |cfg: PomcpConfig| matches!(Pomcp::new(Tiger::default(), cfg), Err(SolverError::InvalidConfig(_)));
    assert!(bad(PomcpConfig { threads: 0, ..config(1, 0) }));
    assert!(bad(PomcpConfig { threads: search::MAX_THREADS + 1, ..config(1, 0) }));
    assert!(bad(PomcpConfig { expand_count: 0, ..config(1, 0) }));
    assert!(bad(PomcpConfig { exploration: Some(f64::NAN), ..config(1, 0) }));
    assert!(bad(PomcpConfig { budget: Budget { time: None, simulations: None }, ..config(1, 0) }));
    assert!(bad(PomcpConfig { initial_particles: 0, ..config(1, 0) }));
    // Far more used to abort the process when the belief was allocated.
    assert!(bad(PomcpConfig { initial_particles: crate::belief::MAX_PARTICLES + 1, ..config(1, 0) }));
    let mut two = Pomcp::new(Tiger::default(), PomcpConfig { threads: 2, ..config(1, 0) }).unwrap();
    assert!(matches!(two.plan_single_threaded(), Err(SolverError::InvalidConfig(_))));
}

#[test]
fn the_new_root_keeps_its_subtree_and_visits() {
    let mut solver = Pomcp::new(Tiger::default(), config(3000, 11)).unwrap();
    solver.plan().unwrap();
    let tree = &solver.trees[0];
    let child = tree.find_root_child(LISTEN, &true).expect("listening was simulated");
    let visits = tree.vnodes[child as usize].visits;
    let grandchildren: Vec<(u32, u32, f64)> =
        tree.children(child).iter().map(|q| (q.action, q.visits, q.value)).collect();
    assert!(visits > 100 && !grandchildren.is_empty());
    let report = solver.update(LISTEN, &true).unwrap();
    assert!(report.node_in_tree);
    assert_eq!(report.reused as u32, visits, "every visit left a particle");
    assert_eq!(solver.root_visits(), u64::from(visits));
    let tree = &solver.trees[0];
    let kept: Vec<(u32, u32, f64)> = tree.root_children().iter().map(|q| (q.action, q.visits, q.value)).collect();
    assert_eq!(kept, grandchildren);
    // The compacted tree is consistent: every edge points at a node, every node is reached once.
    let mut reached = vec![0; tree.vnodes.len()];
    reached[0] = 1;
    for q in &tree.qnodes {
        let mut e = q.first_edge;
        while e != NONE {
            reached[tree.edges[e as usize].child as usize] += 1;
            e = tree.edges[e as usize].next;
        }
    }
    assert!(reached.iter().all(|&n| n == 1));
    // Planning again adds to the kept statistics.
    let plan = solver.plan().unwrap();
    assert_eq!(plan.stats.actions.iter().map(|a| a.visits).sum::<u64>(), u64::from(visits) - 1 + 3000);
}

#[test]
fn reinvigoration_restores_the_belief_size() {
    let mut solver = Pomcp::new(Tiger::default(), config(40, 5)).unwrap();
    solver.plan().unwrap();
    let report = solver.update(LISTEN, &true).unwrap();
    assert!(report.node_in_tree && report.reused > 0 && report.reused < 40);
    assert_eq!(report.transformed, 0);
    assert_eq!(report.rejection, 1000 - report.reused);
    assert_eq!(report.particles, 1000);
    assert_eq!(solver.belief().len(), 1000);
    // P(left | heard left) = 0.85.
    assert!((fraction_left(solver.belief()) - 0.85).abs() < 0.05, "{}", fraction_left(solver.belief()));

    // Extra particles are added even when the tree gave enough.
    let cfg = PomcpConfig {
        reinvigoration: Reinvigoration { min_particles: 10, extra_particles: 7, ..Reinvigoration::default() },
        ..config(200, 5)
    };
    let mut solver = Pomcp::new(Tiger::default(), cfg).unwrap();
    solver.plan().unwrap();
    let report = solver.update(LISTEN, &false).unwrap();
    assert!(report.reused > 10);
    assert_eq!(report.particles, report.reused + 7);
}

#[test]
fn local_transforms_are_used_when_the_model_has_them() {
    let mut solver = Pomcp::new(Tiger { transforms: true, ..Tiger::default() }, config(40, 5)).unwrap();
    solver.plan().unwrap();
    let report = solver.update(LISTEN, &true).unwrap();
    assert_eq!((report.transformed, report.rejection), (1000 - report.reused, 0));
    assert_eq!(solver.belief().len(), 1000);
}

#[test]
fn an_unseen_observation_rebuilds_the_belief() {
    let mut solver = Pomcp::new(Tiger::default(), config(1, 9)).unwrap();
    solver.plan().unwrap();
    // One simulation produced one observation of listening; follow the other.
    let unseen = !(0..2).map(|o| o == 1).find(|o| solver.trees[0].find_root_child(LISTEN, o).is_some()).unwrap();
    let report = solver.update(LISTEN, &unseen).unwrap();
    assert!(!report.node_in_tree);
    assert_eq!((report.reused, report.rejection, report.particles), (0, 1000, 1000));
    assert_eq!(solver.root_visits(), 0);
    solver.plan().unwrap();

    // Without rejection attempts, importance resampling with the likelihood rebuilds it.
    let cfg = PomcpConfig {
        reinvigoration: Reinvigoration { max_attempts_per_particle: 0, ..Reinvigoration::default() },
        ..config(1, 9)
    };
    let mut solver = Pomcp::new(Tiger::default(), cfg).unwrap();
    solver.update(LISTEN, &true).unwrap(); // before any plan: nothing in the tree
    let report = solver.update(LISTEN, &true).unwrap();
    assert_eq!((report.importance, report.particles), (1000, 1000));
    // Two consistent hearings: 0.85² / (0.85² + 0.15²) = 0.9698.
    assert!((fraction_left(solver.belief()) - 0.97).abs() < 0.03);
}

#[test]
fn an_impossible_observation_is_a_typed_error_and_leaves_the_solver_usable() {
    let model = Chain { actions: 2, last: None, heuristic: false };
    let mut solver = Pomcp::new(model, config(50, 1)).unwrap();
    solver.plan().unwrap();
    let visits = solver.root_visits();
    let err = solver.update(0, &7).unwrap_err();
    assert!(matches!(err, SolverError::BeliefDepleted { action: 0, .. }), "{err}");
    assert_eq!(solver.root_visits(), visits);
    assert_eq!(solver.belief().len(), 1000);
    solver.plan().unwrap();
    assert!(matches!(solver.update(5, &0), Err(SolverError::Model(ModelError::InvalidAction { .. }))));
}

#[test]
fn the_deadline_is_honoured() {
    // The solver reads the clock about every 0.2 ms; the 20 ms margin is for the scheduler of a
    // loaded machine (tests run in parallel), and one attempt in three within it is required.
    for threads in [1, 2] {
        let mut elapsed = Vec::new();
        for attempt in 0..3 {
            let cfg = PomcpConfig { budget: Budget::time(Duration::from_millis(50)), threads, ..config(1, attempt) };
            let mut solver = Pomcp::new(Tiger::default(), cfg).unwrap();
            let start = Instant::now();
            let plan = solver.plan().unwrap();
            let t = start.elapsed();
            assert!(t >= Duration::from_millis(50), "{t:?}");
            assert!(plan.stats.simulations > 10);
            elapsed.push(t);
            if t < Duration::from_millis(70) {
                break;
            }
        }
        assert!(elapsed.iter().any(|t| *t < Duration::from_millis(70)), "{threads} threads: {elapsed:?}");
    }
}

fn comparable(plan: &Plan) -> (ActionId, Vec<ActionStats>, u64, u64, usize, usize, usize, usize) {
    let s = &plan.stats;
    (
        plan.action,
        s.actions.clone(),
        s.simulations,
        s.model_steps,
        s.belief_nodes,
        s.action_nodes,
        s.max_tree_depth,
        s.max_depth,
    )
}

#[test]
fn same_seed_same_plans() {
    for threads in [1, 3] {
        let run = |seed| {
            let mut solver = Pomcp::new(Tiger::default(), PomcpConfig { threads, ..config(1500, seed) }).unwrap();
            let first = solver.plan().unwrap();
            solver.update(LISTEN, &true).unwrap();
            let second = solver.plan().unwrap();
            (comparable(&first), comparable(&second), solver.belief().clone())
        };
        let a = run(4);
        assert_eq!(a, run(4), "{threads} threads");
        assert_ne!(a, run(5), "{threads} threads");
        assert_eq!(a.0.2, 1500);
        assert_eq!(a.0.1.iter().map(|s| s.visits).sum::<u64>(), 1500);
    }
}

#[test]
fn tiger_listens_until_two_consistent_hearings_then_opens_the_safe_door() {
    // The tiger is behind the left door and is heard there twice.
    let mut solver = Pomcp::new(Tiger::default(), config(20_000, 1)).unwrap();
    let plan = solver.plan().unwrap();
    assert_eq!(plan.action, LISTEN, "{:?}", plan.stats.actions);
    solver.update(LISTEN, &true).unwrap();
    let plan = solver.plan().unwrap();
    assert_eq!(plan.action, LISTEN, "after one hearing: {:?}", plan.stats.actions);
    solver.update(LISTEN, &true).unwrap();
    let plan = solver.plan().unwrap();
    assert_eq!(plan.action, OPEN_RIGHT, "after two hearings: {:?}", plan.stats.actions);
}

/// Exact finite-horizon Q-values of the classic Tiger at belief `p_left` with `steps` steps to go.
fn tiger_q(p_left: f64, steps: usize) -> [f64; 3] {
    let gamma = 0.95;
    let v = |p: f64, n: usize| if n == 0 { 0.0 } else { tiger_q(p, n).into_iter().fold(f64::MIN, f64::max) };
    let heard_left = 0.85 * p_left + 0.15 * (1.0 - p_left);
    let post_left = 0.85 * p_left / heard_left;
    let post_right = 0.15 * p_left / (1.0 - heard_left);
    let listen = -1.0 + gamma * (heard_left * v(post_left, steps - 1) + (1.0 - heard_left) * v(post_right, steps - 1));
    let reset = gamma * v(0.5, steps - 1);
    let open_left = p_left * -100.0 + (1.0 - p_left) * 10.0 + reset;
    let open_right = p_left * 10.0 + (1.0 - p_left) * -100.0 + reset;
    [listen, open_left, open_right]
}

#[test]
fn classic_tiger_values_approach_the_exact_finite_horizon_values() {
    use crate::models::tiger::{self as t, TigerObservation};
    let cfg = PomcpConfig { depth: DepthRule { epsilon: None, max_depth: Some(2) }, ..config(20_000, 3) };
    let mut solver = Pomcp::new(t::Tiger::default(), cfg).unwrap();
    let plan = solver.plan().unwrap();
    let exact = tiger_q(0.5, 2); // [-1.95, -45.95, -45.95]
    assert_eq!(plan.action, t::LISTEN);
    let listen = plan.stats.action(t::LISTEN).unwrap();
    // UCB's running mean carries the cost of its exploration below the root: a little low.
    assert!(listen.value < exact[0] && listen.value > exact[0] - 1.5, "{listen:?} vs {exact:?}");
    // One step to go after a hearing: listening is worth exactly its reward.
    solver.update(t::LISTEN, &TigerObservation::HeardLeft).unwrap();
    let tree = &solver.trees[0];
    let q = tree.root_children().iter().find(|q| q.action as usize == t::LISTEN).unwrap();
    assert!(q.visits > 1000);
    assert_eq!(q.value, -1.0);
}

#[test]
fn classic_tiger_listens_until_two_consistent_hearings_then_opens_the_safe_door() {
    // The repeating Tiger with a 4-step receding horizon, whose exact policy is: listen, listen
    // after one hearing, open the other door after two consistent ones (`tiger_q`). (With the
    // full γ^d < 0.01 horizon, uniform random rollouts after the reset are so poor that practical
    // budgets keep listening.)
    use crate::models::tiger::{self as t, TigerObservation};
    let b2 = 0.85f64.powi(2) / (0.85f64.powi(2) + 0.15f64.powi(2));
    let argmax = |q: [f64; 3]| (0..3).max_by(|&a, &b| q[a].total_cmp(&q[b])).unwrap();
    assert_eq!([argmax(tiger_q(0.5, 4)), argmax(tiger_q(0.85, 4)), argmax(tiger_q(b2, 4))], [0, 0, 2]);
    for seed in 0..3 {
        let cfg = PomcpConfig { depth: DepthRule { epsilon: Some(0.01), max_depth: Some(4) }, ..config(5000, seed) };
        let mut solver = Pomcp::new(t::Tiger::default(), cfg).unwrap();
        let mut actions = vec![solver.plan().unwrap().action];
        for _ in 0..2 {
            solver.update(t::LISTEN, &TigerObservation::HeardLeft).unwrap();
            actions.push(solver.plan().unwrap().action);
        }
        assert_eq!(actions, vec![t::LISTEN, t::LISTEN, t::OPEN_RIGHT], "seed {seed}");
        // Opening resets the problem: the belief is uniform again.
        solver.update(t::OPEN_RIGHT, &TigerObservation::Nothing).unwrap();
        let left = solver.belief().particles().iter().filter(|d| **d == t::Door::Left).count();
        assert!((left as f64 / solver.belief().len() as f64 - 0.5).abs() < 0.1);
    }
}

/// Plays one episode against `world` from `state`, checking after every update that every particle
/// agrees with the real state on what the agent observes (`agree`). Returns the discounted return
/// and the number of steps.
fn episode<M>(
    solver: &mut Pomcp<M>,
    world: &M,
    mut state: M::State,
    max_steps: usize,
    rng: &mut Rng,
    agree: impl Fn(&M::State, &M::State) -> bool,
) -> (f64, usize)
where
    M: Pomdp + Sync,
    M::State: Send + Sync + std::fmt::Debug,
    M::Observation: Send,
{
    let (mut ret, mut weight) = (0.0, 1.0);
    for t in 0..max_steps {
        let plan = solver.plan().unwrap();
        let mut legal = Vec::new();
        world.legal_actions(&state, &mut legal).unwrap();
        assert!(legal.contains(&plan.action), "step {t}: illegal action {}", plan.action);
        let step = world.step(&state, plan.action, rng).unwrap();
        ret += weight * step.reward;
        weight *= world.discount();
        if step.terminal {
            return (ret, t + 1);
        }
        solver.update(plan.action, &step.observation).unwrap();
        state = step.state;
        let bad = solver.belief().particles().iter().find(|p| !agree(p, &state));
        assert!(bad.is_none(), "step {t}: particle {bad:?} disagrees with the real state {state:?}");
    }
    (ret, max_steps)
}

#[test]
fn rocksample_episode_keeps_a_consistent_belief() {
    use crate::models::rocksample::{RockSample, RockSampleConfig};
    let new = || RockSample::new(RockSampleConfig::new(7, 8)).unwrap();
    let world = new();
    let mut rng = rng::seeded(17);
    let state = world.sample_initial_state(&mut rng).unwrap();
    let mut solver = Pomcp::new(new(), config(300, 17)).unwrap();
    let (ret, steps) = episode(&mut solver, &world, state, 15, &mut rng, |p, s| p.position() == s.position());
    assert!(steps > 0 && ret.is_finite());
}

#[test]
fn tag_episode_keeps_a_consistent_belief() {
    use crate::models::tag::Tag;
    let world = Tag::default();
    let mut rng = rng::seeded(18);
    let state = world.sample_initial_state(&mut rng).unwrap();
    let mut solver = Pomcp::new(Tag::default(), config(500, 18)).unwrap();
    let (ret, steps) = episode(&mut solver, &world, state, 20, &mut rng, |p, s| p.robot() == s.robot());
    assert!(steps > 0 && ret.is_finite());
}

/// Mean discounted return over `episodes` episodes of at most `max_steps` steps.
fn mean_return<M>(new: impl Fn() -> M, cfg: PomcpConfig, episodes: u64, max_steps: usize) -> (f64, f64)
where
    M: Pomdp + Sync,
    M::State: Send + Sync + std::fmt::Debug,
    M::Observation: Send,
{
    let world = new();
    let returns: Vec<f64> = (0..episodes)
        .map(|e| {
            let mut rng = rng::seeded(1000 + e);
            let state = world.sample_initial_state(&mut rng).unwrap();
            let mut solver = Pomcp::new(new(), PomcpConfig { seed: e, ..cfg }).unwrap();
            episode(&mut solver, &world, state, max_steps, &mut rng, |_, _| true).0
        })
        .collect();
    let mean = returns.iter().sum::<f64>() / episodes as f64;
    let sd = (returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (episodes as f64 - 1.0)).sqrt();
    (mean, sd / (episodes as f64).sqrt())
}

/// Quality check on the benchmarks, 20 episodes of at most 100 steps at 20k simulations per step
/// (about 2 minutes: `cargo test --release -p ubnav-core quality -- --ignored --nocapture`). For
/// reference, the literature reports for POMCP about 16–20 on RockSample(7,8) and about −6 on
/// Tag with larger budgets and domain knowledge.
#[test]
#[ignore]
fn quality_on_rocksample_and_tag() {
    use crate::models::rocksample::{RockSample, RockSampleConfig};
    use crate::models::tag::Tag;
    let (rs, rs_se) = mean_return(|| RockSample::new(RockSampleConfig::new(7, 8)).unwrap(), config(20_000, 0), 20, 100);
    println!("RockSample(7,8), 20k simulations/step, uniform rollouts: {rs:.2} ± {rs_se:.2}");
    let (tag, tag_se) = mean_return(Tag::default, config(20_000, 0), 20, 100);
    println!("Tag, 20k simulations/step, uniform rollouts: {tag:.2} ± {tag_se:.2}");
    let smart = PomcpConfig {
        rollout: RolloutPolicy::Preferred,
        preferred_prior: Some(crate::evaluation::SMART_PRIOR),
        ..config(20_000, 0)
    };
    let (rs_k, rs_k_se) = mean_return(|| RockSample::new(RockSampleConfig::new(7, 8)).unwrap(), smart, 20, 100);
    println!("RockSample(7,8), 20k simulations/step, preferred rollouts and prior: {rs_k:.2} ± {rs_k_se:.2}");
    let (tag_k, tag_k_se) = mean_return(Tag::default, smart, 20, 100);
    println!("Tag, 20k simulations/step, preferred rollouts and prior: {tag_k:.2} ± {tag_k_se:.2}");
    assert!(rs > 8.0, "RockSample {rs}");
    assert!(tag > -15.0, "Tag {tag}");
}

#[test]
fn a_new_target_prior_remaps_the_belief() {
    use crate::models::uav::{UavChange, UavModel};
    use crate::scenario::{Scenario, builtin};
    let name = "paper-four-obstacles-tags";
    let model = UavModel::new(&Scenario::from_toml(builtin(name).unwrap(), name).unwrap(), 0).unwrap();
    let mut solver = Pomcp::new(model, PomcpConfig { initial_particles: 200, ..config(100, 3) }).unwrap();
    let uav = |s: &crate::models::uav::UavState| (s.position, s.heading);
    let before: Vec<_> = solver.belief().particles().iter().map(uav).collect();
    let mean = [5.0, 5.0, 0.15];
    solver.apply_change(&UavChange::TargetPrior { mean, sd: Some([0.1, 0.1, 0.0]) }).unwrap();
    let particles = solver.belief().particles();
    assert_eq!(particles.len(), 200);
    // Every target redrawn from the new prior (within 6 sd), the UAV's part of each state kept.
    let far = particles.iter().find(|s| (s.target[0] - mean[0]).hypot(s.target[1] - mean[1]) > 0.6);
    assert!(far.is_none(), "a target of the old prior survives: {far:?}");
    assert_eq!(particles.iter().map(uav).collect::<Vec<_>>(), before);
    assert!(solver.plan().is_ok());
}
