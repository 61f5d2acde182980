//! What a plan reports: the root actions' statistics, the counters of each search thread,
//! their merging over root-parallel trees and the action chosen.

use std::time::{Duration, Instant};

use crate::pomdp::ActionId;
use crate::solvers::SolverError;

/// Statistics of one root action after a plan.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct ActionStats {
    pub action: ActionId,
    /// Visits (with any prior's virtual visits), summed over threads.
    pub visits: u64,
    /// Mean discounted return, visit-weighted over threads.
    pub value: f64,
}

/// What a plan did (serialised in mission records without its time, which they keep apart).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, schemars::JsonSchema)]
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn best_action_is_by_value_then_visits() {
        let a = |action, visits, value| ActionStats { action, visits, value };
        assert_eq!(best_action(&[a(0, 3, 1.0), a(1, 5, 2.0), a(2, 0, 9.0)]), Some(1));
        assert_eq!(best_action(&[a(0, 3, 2.0), a(1, 5, 2.0)]), Some(1));
        assert_eq!(best_action(&[a(0, 0, 2.0)]), None);
    }
}
