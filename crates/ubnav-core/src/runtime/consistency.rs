//! Whether the belief the planner plans from knows what it does not know: at each action's start
//! the particles' horizontal positions are fitted with a Gaussian and the true position is
//! tested against it (normalised estimation error squared, NEES). A consistent belief has the
//! truth inside its 95% region (NEES ≤ χ²₂(0.95) = 5.991) on 95% of the steps and a mean NEES
//! of 2 (the degrees of freedom).

use schemars::JsonSchema;
use serde::Serialize;

use crate::belief::ParticleBelief;
use crate::models::uav::UavState;

/// χ² with 2 degrees of freedom at 0.95.
pub const CHI2_2DOF_95: f64 = 5.991_464_547_107_979;

/// Variance added to each axis of the fit (m²): a belief whose particles all coincide (1 mm).
const MIN_VARIANCE: f64 = 1e-6;

/// The belief against the truth at one action's start (horizontal, m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, JsonSchema)]
pub struct BeliefCheck {
    /// `√(σ_x² + σ_y²)` of the particles.
    pub spread: f64,
    /// The distance from the particles' mean to the true position.
    pub mean_error: f64,
    /// The distance from the observation module's estimate to the true position.
    pub odometry_error: f64,
    /// `(t − μ)ᵀ Σ⁻¹ (t − μ)`, the true position `t` against the fit `N(μ, Σ)`.
    pub nees: f64,
}

impl BeliefCheck {
    /// The check of `belief` against the true position `truth`, the estimate at `estimate`;
    /// `None` for an empty belief.
    pub fn new(belief: &ParticleBelief<UavState>, truth: [f64; 2], estimate: [f64; 2]) -> Option<Self> {
        let p = belief.particles();
        if p.is_empty() {
            return None;
        }
        let n = p.len() as f64;
        let mean = |i: usize| p.iter().map(|s| s.position[i]).sum::<f64>() / n;
        let (mx, my) = (mean(0), mean(1));
        let moment = |f: &dyn Fn(&UavState) -> f64| p.iter().map(f).sum::<f64>() / n;
        let sxx = moment(&|s| (s.position[0] - mx).powi(2)) + MIN_VARIANCE;
        let syy = moment(&|s| (s.position[1] - my).powi(2)) + MIN_VARIANCE;
        let sxy = moment(&|s| (s.position[0] - mx) * (s.position[1] - my));
        let (dx, dy) = (truth[0] - mx, truth[1] - my);
        let det = sxx * syy - sxy * sxy;
        let nees = (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / det;
        let odometry_error = (estimate[0] - truth[0]).hypot(estimate[1] - truth[1]);
        Some(Self { spread: (sxx + syy - 2.0 * MIN_VARIANCE).max(0.0).sqrt(), mean_error: dx.hypot(dy), odometry_error, nees })
    }

    pub fn inside_95(&self) -> bool {
        self.nees <= CHI2_2DOF_95
    }
}

/// The fraction of `checks` inside the 95% region and their mean NEES; `None` without checks.
pub fn summarise<'a>(checks: impl Iterator<Item = &'a BeliefCheck>) -> Option<(f64, f64)> {
    let (mut n, mut inside, mut nees) = (0usize, 0usize, 0.0);
    for c in checks {
        n += 1;
        inside += usize::from(c.inside_95());
        nees += c.nees;
    }
    (n > 0).then(|| (inside as f64 / n as f64, nees / n as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn belief(points: &[[f64; 2]]) -> ParticleBelief<UavState> {
        ParticleBelief::new(points.iter().map(|p| UavState::at_rest([p[0], p[1], 1.0], 0.0, [0.0; 3])).collect())
    }

    #[test]
    fn nees_is_the_mahalanobis_distance_of_the_fit() {
        // Four points at (±1, 0), (0, ±2): mean 0, σx² = 0.5, σy² = 2, no correlation.
        let b = belief(&[[1.0, 0.0], [-1.0, 0.0], [0.0, 2.0], [0.0, -2.0]]);
        let c = BeliefCheck::new(&b, [1.0, 2.0], [0.0, 0.0]).unwrap();
        let expected = 1.0 / (0.5 + MIN_VARIANCE) + 4.0 / (2.0 + MIN_VARIANCE);
        assert!((c.nees - expected).abs() < 1e-9, "{}", c.nees);
        assert!((c.spread - 2.5f64.sqrt()).abs() < 1e-9);
        assert!((c.mean_error - 5f64.sqrt()).abs() < 1e-12 && (c.odometry_error - 5f64.sqrt()).abs() < 1e-12);
        assert!(c.inside_95());
        assert!(!BeliefCheck::new(&b, [3.0, 0.0], [0.0, 0.0]).unwrap().inside_95());
    }

    #[test]
    fn correlation_counts() {
        // Points along the diagonal: a truth on it is close, one across it far.
        let b = belief(&[[-1.0, -1.0], [-0.5, -0.4], [0.5, 0.6], [1.0, 1.0]]);
        let along = BeliefCheck::new(&b, [0.8, 0.8], [0.0; 2]).unwrap();
        let across = BeliefCheck::new(&b, [0.8, -0.8], [0.0; 2]).unwrap();
        assert!(along.nees < 5.0 && across.nees > 100.0, "{} {}", along.nees, across.nees);
    }

    #[test]
    fn summaries_count_the_steps_inside() {
        let c = |nees| BeliefCheck { spread: 0.1, mean_error: 0.0, odometry_error: 0.0, nees };
        let checks = [c(1.0), c(3.0), c(7.0), c(1.0)];
        assert_eq!(summarise(checks.iter()), Some((0.75, 3.0)));
        assert_eq!(summarise([].iter()), None);
    }
}
