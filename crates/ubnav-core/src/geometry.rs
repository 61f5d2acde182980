//! Axis-aligned boxes and points in the paper's world frame (x, y on the floor, z up; metres), and
//! angles.

use serde::{Deserialize, Serialize};

pub type Vec3 = [f64; 3];

/// An axis-aligned box `[min, max]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    pub fn contains(&self, p: Vec3) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    /// Whether `other` lies entirely inside `self`.
    pub fn encloses(&self, other: &Aabb) -> bool {
        self.contains(other.min) && self.contains(other.max)
    }

    /// Squared Euclidean distance from `p` to the box (0 inside).
    #[inline]
    pub fn distance_squared(&self, p: Vec3) -> f64 {
        let mut d2 = 0.0;
        for i in 0..3 {
            let d = (self.min[i] - p[i]).max(0.0).max(p[i] - self.max[i]);
            d2 += d * d;
        }
        d2
    }

    /// The box grown by `margin` on every side.
    pub fn inflated(&self, margin: f64) -> Aabb {
        Aabb { min: self.min.map(|v| v - margin), max: self.max.map(|v| v + margin) }
    }

    pub fn intersects(&self, other: &Aabb) -> bool {
        (0..3).all(|i| self.min[i] <= other.max[i] && other.min[i] <= self.max[i])
    }

    /// The smallest box holding both points.
    pub fn spanning(a: Vec3, b: Vec3) -> Aabb {
        Aabb { min: [a[0].min(b[0]), a[1].min(b[1]), a[2].min(b[2])], max: [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])] }
    }

    /// Whether the open segment from `a` to `b` passes through the box's interior (slab test);
    /// segments that only touch a face do not count, so a tag on a face is not hidden by the
    /// box it is printed on.
    pub fn segment_crosses_interior(&self, a: Vec3, b: Vec3) -> bool {
        const EPS: f64 = 1e-9;
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        for i in 0..3 {
            let d = b[i] - a[i];
            let (lo, hi) = (self.min[i] + EPS, self.max[i] - EPS);
            if d.abs() < 1e-15 {
                if a[i] <= lo || a[i] >= hi {
                    return false;
                }
                continue;
            }
            let (mut ta, mut tb) = ((lo - a[i]) / d, (hi - a[i]) / d);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 >= t1 {
                return false;
            }
        }
        true
    }
}

/// The smaller of two finite values in one instruction (`f64::min` adds NaN handling).
#[inline]
pub(crate) fn lesser(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// The larger of two finite values in one instruction (`f64::max` adds NaN handling).
#[inline]
pub(crate) fn greater(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// The angle in (−π, π] equal to `a` modulo 2π.
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if a > -PI && a <= PI {
        return a;
    }
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w == -PI { PI } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Aabb {
        Aabb::new([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    }

    #[test]
    fn distance_to_box() {
        let b = unit();
        assert_eq!(b.distance_squared([0.5, 0.5, 0.5]), 0.0);
        assert!((b.distance_squared([2.0, 0.5, 0.5]) - 1.0).abs() < 1e-12);
        // Corner: (1,1,1) to (2,2,2) is √3 away.
        assert!((b.distance_squared([2.0, 2.0, 2.0]) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn segments_and_interiors() {
        let b = unit();
        assert!(b.segment_crosses_interior([-1.0, 0.5, 0.5], [2.0, 0.5, 0.5]));
        assert!(!b.segment_crosses_interior([-1.0, 1.5, 0.5], [2.0, 1.5, 0.5]));
        // Ending on a face: touches, does not cross.
        assert!(!b.segment_crosses_interior([0.5, -1.0, 0.5], [0.5, 0.0, 0.5]));
        assert!(!b.segment_crosses_interior([-1.0, -1.0, 0.5], [-0.5, 3.0, 0.5]));
    }

    #[test]
    fn enclosure_and_overlap() {
        let region = Aabb::new([0.0; 3], [5.0; 3]);
        assert!(region.encloses(&unit()));
        assert!(!unit().encloses(&region));
        assert!(unit().intersects(&Aabb::new([0.5; 3], [3.0; 3])));
        assert!(!unit().intersects(&Aabb::new([1.5; 3], [3.0; 3])));
    }

    #[test]
    fn angles_wrap_into_half_open_interval() {
        use std::f64::consts::PI;
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.1) - 0.1).abs() < 1e-12);
    }
}
