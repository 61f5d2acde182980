//! How deep a simulation goes below the root.

use crate::solvers::SolverError;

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
}
