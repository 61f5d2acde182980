//! The virtual statistics a model's preferred actions start with (domain knowledge in the
//! tree).

use crate::pomdp::Pomdp;

/// Virtual statistics given to a model's preferred actions when a node is expanded (POMCP's
/// "preferred actions" knowledge): they start with `visits` visits of mean `value`, where
/// `value` is in units of the model's reward range `r_max − r_min`, so that one prior suits
/// models whose returns differ by orders of magnitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    pub visits: u32,
    pub value: f64,
}

impl Prior {
    /// This prior with its value in the model's reward units.
    pub(super) fn in_reward_units<M: Pomdp>(self, model: &M) -> Self {
        let (lo, hi) = model.reward_range();
        Self { value: self.value * (hi - lo), ..self }
    }
}
