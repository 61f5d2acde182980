//! Where the rollouts of the stored leaves went: for every leaf valued by a rollout, the box
//! that the places ([`Pomdp::place`]) of the rollout's states span. Rollouts are not stored (as
//! in TAPIR), so without the box a rollout that crossed a change would keep its old return: in
//! the UAV study, rollouts through a gap that a new pole closes kept the revised tree's root
//! value 11–18 above a fresh tree's. A change whose regions meet a leaf's box makes the leaf's
//! value stale, and the revision values it again. A model without places gives no boxes: then
//! every rollout meets every change.

use crate::pomdp::{MAX_PLACE_DIMS, Pomdp};

use crate::changes::AffectedRegion;

/// The box a rollout's places span, grown while it runs.
#[derive(Debug, Clone, Copy)]
pub(super) struct PathBox {
    min: [f64; MAX_PLACE_DIMS],
    max: [f64; MAX_PLACE_DIMS],
    dims: usize,
}

impl PathBox {
    pub fn new() -> Self {
        Self { min: [f64::INFINITY; MAX_PLACE_DIMS], max: [f64::NEG_INFINITY; MAX_PLACE_DIMS], dims: 0 }
    }

    #[inline]
    pub fn add<M: Pomdp>(&mut self, model: &M, state: &M::State) {
        let mut place = [0.0; MAX_PLACE_DIMS];
        self.dims = model.place(state, &mut place);
        for ((lo, hi), &x) in self.min.iter_mut().zip(&mut self.max).zip(&place[..self.dims]) {
            *lo = lo.min(x);
            *hi = hi.max(x);
        }
    }
}

/// The `f32` next to the finite `f` toward −∞ (`f32::next_down`, newer than the crate's MSRV).
fn next_below(f: f32) -> f32 {
    match f {
        0.0 => -f32::from_bits(1),
        f if f > 0.0 => f32::from_bits(f.to_bits() - 1),
        f => f32::from_bits(f.to_bits() + 1),
    }
}

/// The largest `f32` not above `x`.
fn down(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) > x { next_below(f) } else { f }
}

/// The smallest `f32` not below `x`.
fn up(x: f64) -> f32 {
    -down(-x)
}

/// The boxes of the rollout-valued leaves, in increasing entry order (a leaf is recorded when it
/// is created, at the end of the arena).
#[derive(Debug, Clone, Default)]
pub(super) struct RolloutPaths {
    leaves: Vec<u32>,
    /// Per leaf, `dims` lower then `dims` upper bounds, rounded outwards to `f32`.
    bounds: Vec<f32>,
    /// Coordinates per place (0 when the model has none).
    dims: usize,
}

impl RolloutPaths {
    pub fn clear(&mut self) {
        self.leaves.clear();
        self.bounds.clear();
    }

    pub fn bytes(&self) -> usize {
        self.leaves.len() * size_of::<u32>() + self.bounds.len() * size_of::<f32>()
    }

    /// Records the box of the rollout that valued `leaf` (newer than every recorded leaf).
    pub fn record(&mut self, leaf: u32, path: &PathBox) {
        debug_assert!(self.leaves.last().is_none_or(|&l| l < leaf), "leaves are recorded in entry order");
        if self.leaves.is_empty() {
            self.dims = path.dims;
        }
        debug_assert_eq!(self.dims, path.dims, "a model's places have one number of coordinates");
        self.leaves.push(leaf);
        self.bounds.extend(path.min[..self.dims].iter().map(|&x| down(x)));
        self.bounds.extend(path.max[..self.dims].iter().map(|&x| up(x)));
    }

    /// Whether the box of the `i`-th recorded leaf meets a region (always, without places).
    fn meets<K: rstar::Point<Scalar = f64>>(&self, i: usize, regions: &[AffectedRegion<K>]) -> bool {
        let n = self.dims;
        let (lo, hi) = self.bounds[2 * n * i..2 * n * (i + 1)].split_at(n);
        let dims = n.min(K::DIMENSIONS);
        regions.iter().any(|r| (0..dims).all(|d| f64::from(lo[d]) <= r.max.nth(d) && f64::from(hi[d]) >= r.min.nth(d)))
    }

    /// The recorded leaves whose rollout met a region, in increasing order.
    pub fn reached<'a, K: rstar::Point<Scalar = f64>>(&'a self, regions: &'a [AffectedRegion<K>]) -> impl Iterator<Item = u32> + 'a {
        (0..self.leaves.len()).filter(move |&i| self.meets(i, regions)).map(move |i| self.leaves[i])
    }

    /// Whether `leaf` was valued by a rollout that met a region.
    pub fn is_reached<K: rstar::Point<Scalar = f64>>(&self, leaf: u32, regions: &[AffectedRegion<K>]) -> bool {
        self.leaves.binary_search(&leaf).is_ok_and(|i| self.meets(i, regions))
    }

    /// Follows a compaction that kept the entries of `sequences` (in arena order, as
    /// `(first, last)`), moved to the front one after another: the leaves of other sequences go.
    pub fn renumber(&mut self, sequences: &[(u32, u32)]) {
        let n = 2 * self.dims;
        let (mut leaves, mut bounds) = (Vec::new(), Vec::new());
        let (mut i, mut c) = (0, 0u32);
        for &(first, last) in sequences {
            while i < self.leaves.len() && self.leaves[i] < last {
                i += 1;
            }
            if i < self.leaves.len() && self.leaves[i] == last {
                leaves.push(c + (last - first));
                bounds.extend_from_slice(&self.bounds[n * i..n * (i + 1)]);
            }
            c += last - first + 1;
        }
        (self.leaves, self.bounds) = (leaves, bounds);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::changes::ChangeFlags;

    fn region(min: [f64; 2], max: [f64; 2]) -> AffectedRegion<[f64; 2]> {
        AffectedRegion { min, max, flags: ChangeFlags::TRANSITION }
    }

    fn path(points: &[[f64; 2]]) -> PathBox {
        let mut b = PathBox::new();
        for p in points {
            b.dims = 2;
            for d in 0..2 {
                b.min[d] = b.min[d].min(p[d]);
                b.max[d] = b.max[d].max(p[d]);
            }
        }
        b
    }

    #[test]
    fn a_change_reaches_the_rollouts_whose_box_it_meets() {
        let mut paths = RolloutPaths::default();
        paths.record(3, &path(&[[0.0, 0.0], [2.0, 1.0]]));
        paths.record(9, &path(&[[5.0, 5.0], [6.0, 5.5]]));
        // 0.1 is no f32: the box is rounded outwards, so a region touching it still meets it.
        paths.record(12, &path(&[[0.1, 0.1]]));
        let touching = [region([2.0, 1.0], [3.0, 3.0])];
        assert_eq!(paths.reached(&touching).collect::<Vec<_>>(), vec![3]);
        assert_eq!(paths.reached(&[region([0.1, 0.1], [0.1, 0.1])]).collect::<Vec<_>>(), vec![3, 12]);
        assert_eq!(paths.reached(&[region([3.0, 0.0], [4.0, 9.0])]).count(), 0);
        assert!(paths.is_reached(9, &[region([5.5, 5.2], [5.6, 5.3])]));
        assert!(!paths.is_reached(10, &[region([-9.0, -9.0], [9.0, 9.0])]), "10 was no rollout leaf");
    }

    #[test]
    fn bounds_round_outwards() {
        for x in [0.1, -0.1, 1e-40, -1e-40, 3.0, 1e30, -7.3] {
            assert!(f64::from(down(x)) <= x && f64::from(up(x)) >= x, "{x}");
            assert!(f64::from(up(x)) - f64::from(down(x)) <= 2.0 * f64::from(f32::EPSILON) * x.abs().max(1e-38), "{x}: tight");
        }
        assert_eq!((down(0.0), up(0.0), down(3.0)), (0.0, 0.0, 3.0));
    }

    #[test]
    fn without_places_every_rollout_meets_every_change() {
        let mut paths = RolloutPaths::default();
        paths.record(4, &PathBox::new());
        paths.record(7, &PathBox::new());
        assert_eq!(paths.reached(&[region([100.0, 100.0], [101.0, 101.0])]).collect::<Vec<_>>(), vec![4, 7]);
    }

    #[test]
    fn a_compaction_keeps_the_leaves_of_the_kept_sequences_renumbered() {
        let mut paths = RolloutPaths::default();
        for (leaf, x) in [(2, 0.0), (5, 1.0), (9, 2.0)] {
            paths.record(leaf, &path(&[[x, x]]));
        }
        // Kept: entries 3..=5 and 6..=9 (whose last entries are the leaves 5 and 9); 0..=2 goes.
        paths.renumber(&[(3, 5), (6, 9)]);
        assert_eq!(paths.leaves, vec![2, 6]);
        assert_eq!(paths.reached(&[region([2.0, 2.0], [2.0, 2.0])]).collect::<Vec<_>>(), vec![6]);
        assert_eq!(paths.reached(&[region([0.0, 0.0], [0.0, 0.0])]).count(), 0);
    }
}
