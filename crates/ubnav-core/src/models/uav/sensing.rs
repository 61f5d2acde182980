//! The observation model of Section 4.5.
//!
//! An observation is (1) the UAV position observed with Gaussian odometry error, discretised to
//! cells; (2) the same with the much smaller error of an AR-tag fix when a tag is inside the
//! front camera's field of view and range, together with the tag's id; and (3) whether the
//! target is inside the downward camera's footprint and, when it is, its cell in the image.
//!
//! Downward camera (Figure 4): at altitude `z_a` the footprint is `w_c = z_a·α_w` wide (across
//! the UAV, along its body y axis) and `h_c = z_a·α_h` high (along the heading), centred
//! `z_a·α_s` ahead of the UAV. Image column 0 is the footprint's left edge, row 0 its front edge.
//! With `footprint_height = "above_target"` the height above the target, `z_a − z_t`, takes
//! `z_a`'s place and the footprint lies on the target's plane instead of the floor.

use crate::geometry::{Aabb, Vec3};
use crate::rng::{self, Rng};
use crate::scenario::{Face, FootprintHeight, Scenario};

use super::state::UavState;

/// `(sin Ψ, cos Ψ)` of the heading the sensors are evaluated at, computed once per step by the
/// caller.
pub(crate) type Trig = (f64, f64);

/// A discrete observation. Hashable and cheap to compare, for tree branching.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct UavObservation {
    /// The observed position's cell: `floor(p / cell_size)` per axis.
    pub cell: [i32; 3],
    /// The AR tag read by the front camera, if any.
    pub tag: Option<u32>,
    /// The target's `[column, row]` in the downward image, if in view.
    pub target: Option<[u16; 2]>,
}

/// The downward camera's footprint on the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    pub center: [f64; 2],
    /// Unit vector along the heading (the footprint's height direction).
    pub forward: [f64; 2],
    pub half_width: f64,
    pub half_height: f64,
}

impl Footprint {
    /// The four corners, front-left first, counter-clockwise seen from above.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        let [fx, fy] = self.forward;
        let (lx, ly) = (-fy, fx);
        let corner = |a: f64, b: f64| [self.center[0] + a * fx + b * lx, self.center[1] + a * fy + b * ly];
        let (h, w) = (self.half_height, self.half_width);
        [corner(h, w), corner(-h, w), corner(-h, -w), corner(h, -w)]
    }
}

#[derive(Debug, Clone)]
struct TagGeometry {
    id: u32,
    center: Vec3,
    normal: Vec3,
}

#[derive(Debug, Clone)]
pub(crate) struct Sensing {
    cell_size: Vec3,
    odometry_sd: Vec3,
    tag_sd: Vec3,
    tags: Vec<TagGeometry>,
    range: f64,
    tan_half_hfov: f64,
    tan_half_vfov: f64,
    cos_max_incidence: f64,
    alpha_w: f64,
    alpha_h: f64,
    alpha_s: f64,
    /// The footprint is sized from the height above the target, not the altitude.
    above_target: bool,
    /// Distance per metre of altitude from the UAV to the footprint's farthest corner.
    footprint_reach: f64,
    image_cells: [u32; 2],
}

impl Sensing {
    pub(crate) fn new(s: &Scenario, obstacles: &[Aabb]) -> Self {
        let o = &s.observation;
        let tags = s
            .obstacles
            .iter()
            .zip(obstacles)
            .flat_map(|(obstacle, b)| obstacle.tags.iter().map(move |t| TagGeometry { id: t.id, center: t.center.unwrap_or_else(|| face_center(b, t.face)), normal: t.face.normal() }))
            .collect();
        let f = &o.front_camera;
        let d = &o.down_camera;
        Self {
            cell_size: o.cell_size,
            odometry_sd: o.odometry_sd,
            tag_sd: o.tag_sd,
            tags,
            range: f.range,
            tan_half_hfov: (f.horizontal_fov_deg.to_radians() / 2.0).tan(),
            tan_half_vfov: (f.vertical_fov_deg.to_radians() / 2.0).tan(),
            cos_max_incidence: f.max_incidence_deg.to_radians().cos(),
            alpha_w: d.alpha_w,
            alpha_h: d.alpha_h,
            alpha_s: d.alpha_s,
            above_target: d.footprint_height == FootprintHeight::AboveTarget,
            footprint_reach: d.alpha_s.abs() + 0.5 * d.alpha_w.hypot(d.alpha_h),
            image_cells: d.image_cells,
        }
    }

    pub(crate) fn tag_count(&self) -> usize {
        self.tags.len()
    }

    pub(crate) fn tag_id(&self, index: usize) -> u32 {
        self.tags[index].id
    }

    pub(crate) fn image_cells(&self) -> [u32; 2] {
        self.image_cells
    }

    /// The distance from the UAV to the footprint's farthest corner at camera height `h`
    /// ([`Sensing::camera_height`]).
    pub(crate) fn footprint_reach(&self, h: f64) -> f64 {
        h.max(0.0) * self.footprint_reach
    }

    /// The height that sizes the footprint of `s`: its altitude, or its height above the target.
    #[inline]
    pub(crate) fn camera_height(&self, s: &UavState) -> f64 {
        if self.above_target { s.position[2] - s.target[2] } else { s.position[2] }
    }

    pub(crate) fn odometry_sd(&self) -> Vec3 {
        self.odometry_sd
    }

    pub(crate) fn cell_of(&self, p: Vec3) -> [i32; 3] {
        std::array::from_fn(|i| floor_i32(p[i] / self.cell_size[i]))
    }

    /// The point of the footprint's plane (the floor, or the target's plane) under the centre
    /// of image cell `[column, row]`.
    pub(crate) fn image_cell_center(&self, s: &UavState, trig: Trig, cell: [u16; 2]) -> Vec3 {
        let fp = self.footprint(s, trig);
        let offset = |c: u16, n: u32, half: f64| (0.5 - (c as f64 + 0.5) / n as f64) * 2.0 * half;
        let (across, along) = (offset(cell[0], self.image_cells[0], fp.half_width), offset(cell[1], self.image_cells[1], fp.half_height));
        let [fx, fy] = fp.forward;
        let plane = if self.above_target { s.target[2] } else { 0.0 };
        [fp.center[0] + along * fx - across * fy, fp.center[1] + along * fy + across * fx, plane]
    }

    pub(crate) fn footprint(&self, s: &UavState, (sin, cos): Trig) -> Footprint {
        let z = self.camera_height(s);
        let shift = z * self.alpha_s;
        Footprint {
            center: [s.position[0] + shift * cos, s.position[1] + shift * sin],
            forward: [cos, sin],
            half_width: 0.5 * z * self.alpha_w,
            half_height: 0.5 * z * self.alpha_h,
        }
    }

    /// The target's cell in the downward image, `None` when it is out of view or an obstacle
    /// stands between the camera and it (a wall hides what lies behind it, as it hides a tag).
    /// Inlined up to the cheap rejection, which settles most calls.
    #[inline]
    pub(crate) fn target_image_cell(&self, s: &UavState, trig: Trig, obstacles: &[Aabb]) -> Option<[u16; 2]> {
        let z = s.position[2];
        if z <= 0.0 || s.target[2] >= z {
            return None;
        }
        // Cheap rejection before any trigonometry: the footprint lies within this radius.
        let reach = self.footprint_reach(self.camera_height(s));
        let (dx, dy) = (s.target[0] - s.position[0], s.target[1] - s.position[1]);
        if dx * dx + dy * dy > reach * reach {
            return None;
        }
        self.target_cell_near(s, trig, obstacles)
    }

    /// [`Sensing::target_image_cell`] for a target within the footprint's reach.
    #[inline(never)]
    fn target_cell_near(&self, s: &UavState, trig: Trig, obstacles: &[Aabb]) -> Option<[u16; 2]> {
        let fp = self.footprint(s, trig);
        let (dx, dy) = (s.target[0] - fp.center[0], s.target[1] - fp.center[1]);
        let along = dx * fp.forward[0] + dy * fp.forward[1];
        let across = -dx * fp.forward[1] + dy * fp.forward[0];
        if along.abs() > fp.half_height || across.abs() > fp.half_width || hidden(obstacles, s.position, s.target) {
            return None;
        }
        let cell = |offset: f64, half: f64, n: u32| floor_i32((0.5 - 0.5 * offset / half) * n as f64).clamp(0, n as i32 - 1) as u16;
        Some([cell(across, fp.half_width, self.image_cells[0]), cell(along, fp.half_height, self.image_cells[1])])
    }

    /// The image cell `[column, row]` of a detection at camera angles `[angle_x, angle_y]`
    /// (rad) from the image centre, `angle_x` towards the body's right, `angle_y` towards its
    /// back (image rows grow downwards, row 0 is the front edge): a ray at those angles meets the
    /// floor `z·tan(angle)` from the footprint's centre, and the footprint is `z·α_w` by `z·α_h`,
    /// so the altitude cancels. `None` outside the image.
    pub(crate) fn image_cell_of_angles(&self, [angle_x, angle_y]: [f64; 2]) -> Option<[u16; 2]> {
        let cell = |angle: f64, alpha: f64, n: u32| {
            let fraction = 0.5 + angle.tan() / alpha;
            (0.0..=1.0).contains(&fraction).then(|| floor_i32(fraction * n as f64).clamp(0, n as i32 - 1) as u16)
        };
        Some([cell(angle_x, self.alpha_w, self.image_cells[0])?, cell(angle_y, self.alpha_h, self.image_cells[1])?])
    }

    /// The camera angles `[angle_x, angle_y]` of the centre of image cell `[column, row]`: the
    /// inverse of [`Self::image_cell_of_angles`].
    pub(crate) fn image_cell_angles(&self, cell: [u16; 2]) -> [f64; 2] {
        let angle = |c: u16, alpha: f64, n: u32| (((c as f64 + 0.5) / n as f64 - 0.5) * alpha).atan();
        [angle(cell[0], self.alpha_w, self.image_cells[0]), angle(cell[1], self.alpha_h, self.image_cells[1])]
    }

    /// The centre of the AR tag `id`, if the scenario has one.
    pub(crate) fn tag_center(&self, id: u32) -> Option<Vec3> {
        self.tags.iter().find(|t| t.id == id).map(|t| t.center)
    }

    /// The index of the nearest tag the front camera reads: within range, inside both fields of
    /// view, facing the camera closely enough, and with no obstacle in the line of sight.
    pub(crate) fn visible_tag(&self, s: &UavState, (sin, cos): Trig, obstacles: &[Aabb]) -> Option<usize> {
        // Most scenarios carry no tags: skip the loop's set-up.
        if self.tags.is_empty() {
            return None;
        }
        let p = s.position;
        let mut best: Option<(usize, f64)> = None;
        for (i, t) in self.tags.iter().enumerate() {
            let v = [t.center[0] - p[0], t.center[1] - p[1], t.center[2] - p[2]];
            let d2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            if d2 > self.range * self.range || best.is_some_and(|(_, b)| b <= d2) {
                continue;
            }
            let ahead = v[0] * cos + v[1] * sin;
            let left = -v[0] * sin + v[1] * cos;
            let facing = -(v[0] * t.normal[0] + v[1] * t.normal[1] + v[2] * t.normal[2]);
            let visible = ahead > 0.0
                && left.abs() <= ahead * self.tan_half_hfov
                && v[2].abs() <= ahead.hypot(left) * self.tan_half_vfov
                && facing >= d2.sqrt() * self.cos_max_incidence
                && !hidden(obstacles, p, t.center);
            if visible {
                best = Some((i, d2));
            }
        }
        best.map(|(i, _)| i)
    }

    /// A noisy observation of `s`, whose target image cell `target` the caller has found.
    pub(crate) fn observe(&self, s: &UavState, trig: Trig, obstacles: &[Aabb], target: Option<[u16; 2]>, rng: &mut Rng) -> UavObservation {
        let tag = self.visible_tag(s, trig, obstacles);
        let sd = if tag.is_some() { &self.tag_sd } else { &self.odometry_sd };
        // Drawn x, y, z in turn, spelt out: a loop keeps the generator's state in memory.
        let noise = [rng::standard_normal(rng), rng::standard_normal(rng), rng::standard_normal(rng)];
        let cell = self.cell_of(std::array::from_fn(|i| s.position[i] + sd[i] * noise[i]));
        UavObservation { cell, tag: tag.map(|i| self.tags[i].id), target }
    }

    /// `p(o | s')`: the tag and image parts are deterministic given `s'`; the position part is
    /// the Gaussian mass of the observed cell, per axis.
    pub(crate) fn likelihood(&self, s: &UavState, trig: Trig, obstacles: &[Aabb], o: &UavObservation) -> f64 {
        let tag = self.visible_tag(s, trig, obstacles);
        if o.tag != tag.map(|i| self.tags[i].id) || o.target != self.target_image_cell(s, trig, obstacles) {
            return 0.0;
        }
        let sd = if tag.is_some() { &self.tag_sd } else { &self.odometry_sd };
        (0..3).map(|i| cell_mass(s.position[i], sd[i], o.cell[i], self.cell_size[i])).product()
    }
}

/// Whether an obstacle's interior lies on the line of sight from `eye` to `point` (one that only
/// touches a face does not hide a tag printed on it).
#[inline]
fn hidden(obstacles: &[Aabb], eye: Vec3, point: Vec3) -> bool {
    obstacles.iter().any(|o| o.segment_crosses_interior(eye, point))
}

/// `floor(x)` as an integer without a libm call (the baseline x86-64 target has no rounding
/// instruction); exact for |x| < 2³¹, which covers every cell index.
#[inline]
fn floor_i32(x: f64) -> i32 {
    let t = x as i32;
    t - ((x < t as f64) as i32)
}

/// The probability that `x + N(0, sd²)` falls in cell `cell` of width `size`.
fn cell_mass(x: f64, sd: f64, cell: i32, size: f64) -> f64 {
    let (lo, hi) = (cell as f64 * size, (cell as f64 + 1.0) * size);
    if sd == 0.0 {
        return if x >= lo && x < hi { 1.0 } else { 0.0 };
    }
    let phi = |v: f64| 0.5 * libm::erfc(-(v - x) / (sd * std::f64::consts::SQRT_2));
    phi(hi) - phi(lo)
}

fn face_center(b: &Aabb, face: Face) -> Vec3 {
    let mut c = std::array::from_fn(|i| 0.5 * (b.min[i] + b.max[i]));
    let (axis, at_max) = face.axis();
    c[axis] = if at_max { b.max[axis] } else { b.min[axis] };
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_mass_is_gaussian_mass() {
        // Centred in a 0.3 m cell with sd 0.15: P(|N(0,1)| < 1) = 0.682689.
        assert!((cell_mass(0.15, 0.15, 0, 0.3) - 0.682_689_5).abs() < 1e-6);
        // The cell one to the right: P(1 < N < 3) = 0.157305.
        assert!((cell_mass(0.15, 0.15, 1, 0.3) - 0.157_305_4).abs() < 1e-6);
        let total: f64 = (-20..20).map(|c| cell_mass(0.37, 0.2, c, 0.3)).sum();
        assert!((total - 1.0).abs() < 1e-12);
        assert_eq!(cell_mass(0.1, 0.0, 0, 0.3), 1.0);
        assert_eq!(cell_mass(0.1, 0.0, 1, 0.3), 0.0);
    }

    #[test]
    fn integer_floor() {
        for x in [-2.5, -2.0, -0.1, 0.0, 0.3, 1.0, 7.99, -1e-12] {
            assert_eq!(floor_i32(x), x.floor() as i32, "{x}");
        }
    }

    #[test]
    fn face_centres() {
        let b = Aabb::new([0.0, 0.0, 0.0], [2.0, 4.0, 1.0]);
        assert_eq!(face_center(&b, Face::NegY), [1.0, 0.0, 0.5]);
        assert_eq!(face_center(&b, Face::PosX), [2.0, 2.0, 0.5]);
    }
}
