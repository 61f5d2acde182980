//! Action selection inside the tree: the UCB1 rule.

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

#[cfg(test)]
mod tests {
    use super::*;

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
}
