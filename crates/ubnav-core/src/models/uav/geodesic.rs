//! The geodesic guide: the length of the shortest collision-free route of the UAV's sphere from
//! any point of the flying region to the target, in 3-D (a low obstacle can be overflown).
//!
//! The region is cut into cells of at most [`CELL`] on each axis; a cell is free when a sphere
//! of the collision radius at its centre clears every obstacle (the region's walls bound the
//! centre only, as the transition does). The distance field is Dijkstra's over the free cells
//! with their 26 neighbours, from the cells whose centre lies within the collision radius of the
//! target horizontally, at any altitude (a UAV above the target sees it). Vertical steps cost
//! `vertical_cost` times their length: with the actions' horizontal speed over their climb
//! speed the field is the flight time at the horizontal speed, climbs included.
//!
//! The guide keeps off the walls where it has room: a step into a cell whose centre clears the
//! obstacles (less the radius) or the region's sides by less than `comfort` costs up to
//! [`CROWDING_COST`] times more, so the field's descent runs down the middle of a corridor and
//! through a door's centre instead of grazing its edge at the radius (a rollout grazing a wall
//! collides at the first wobble). The model's guide has [`COMFORT`]; with `comfort` 0 the field is
//! the shortest route's length.
//!
//! Cells are tested with the radius less half a cell, so a gap the sphere fits through always
//! holds a row of free centres (the field never calls a passable gap closed; gaps narrower than
//! the sphere by less than half a cell may pass). Diagonal steps are 26-neighbour chords: in
//! open space the field overestimates a straight route by at most ~8% (a route at 22.5° to the
//! axes).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use serde::Serialize;

use crate::error::ScenarioError;
use crate::geometry::{Aabb, Vec3};
use crate::scenario::Scenario;

use super::UavModel;

/// The largest cell edge (m).
pub const CELL: f64 = 0.1;

/// The model's guide keeps this far (m) beyond its collision radius off obstacles and the
/// region's sides where it can: half of what the generated layouts' narrowest passage (1.4 m)
/// leaves the paper's 0.6 m sphere, less a little.
pub const COMFORT: f64 = 0.3;

/// What a step costs, per metre, at the least clearance (at `comfort` and beyond: 1).
pub const CROWDING_COST: f32 = 2.0;

/// Cells at the most (8 bytes each): past this the cells grow, so the field stays within 32 MB.
const MAX_CELLS: f64 = 4.0e6;

/// A distance field to one target.
#[derive(Clone)]
pub struct Geodesic {
    min: Vec3,
    /// Cell edges per axis and their inverses.
    edge: Vec3,
    inverse: Vec3,
    dims: [usize; 3],
    /// Distance (m) from each cell's centre, crowding included; infinite for blocked or
    /// unreachable cells.
    distance: Vec<f32>,
    /// The length (m) of the route the distance descends along from each cell's centre: the
    /// distance without the crowding.
    length: Vec<f32>,
    /// The 26 neighbour offsets: index step, step length (weighted).
    neighbours: Vec<(isize, [i8; 3], f32)>,
}

impl std::fmt::Debug for Geodesic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Geodesic").field("dims", &self.dims).field("edge", &self.edge).finish_non_exhaustive()
    }
}

impl Geodesic {
    /// The field of `region` with `obstacles`, for a sphere of `radius`, to `target`, keeping
    /// `comfort` beyond the radius where it can.
    pub fn new(region: &Aabb, obstacles: &[Aabb], radius: f64, target: Vec3, vertical_cost: f64, comfort: f64) -> Self {
        let extent: Vec3 = std::array::from_fn(|a| (region.max[a] - region.min[a]).max(0.0));
        let volume = extent.iter().map(|e| e.max(CELL)).product::<f64>();
        let largest = CELL.max((volume / MAX_CELLS).cbrt());
        let dims: [usize; 3] = std::array::from_fn(|a| ((extent[a] / largest).ceil() as usize).max(1));
        let edge: Vec3 = std::array::from_fn(|a| if extent[a] > 0.0 { extent[a] / dims[a] as f64 } else { largest });
        let mut field = Self {
            min: region.min,
            edge,
            inverse: edge.map(|e| 1.0 / e),
            dims,
            distance: vec![f32::INFINITY; dims[0] * dims[1] * dims[2]],
            length: vec![f32::INFINITY; dims[0] * dims[1] * dims[2]],
            neighbours: Vec::new(),
        };
        field.neighbours = field.neighbour_steps(vertical_cost);
        let crowding = field.crowding(region, obstacles, radius, comfort);
        field.search(&crowding, radius, target);
        field
    }

    /// The distance (m) from `p` to the target along the route, the crowding near walls
    /// included (the guide's cost); infinite where no route leads.
    #[inline]
    pub fn distance(&self, p: Vec3) -> f64 {
        self.interpolate(&self.distance, p)
    }

    /// The length (m) of the route from `p` that [`Geodesic::distance`] descends along;
    /// infinite where no route leads.
    #[inline]
    pub fn length(&self, p: Vec3) -> f64 {
        self.interpolate(&self.length, p)
    }

    /// `field` at `p`: trilinear between the eight cell centres around `p` when all are
    /// reached, else the least of a reached centre's value plus the straight way to it.
    #[inline]
    fn interpolate(&self, field: &[f32], p: Vec3) -> f64 {
        let mut base = 0usize;
        let mut frac = [0.0; 3];
        let mut step = [0usize; 3];
        let mut stride = 1usize;
        for a in 0..3 {
            let last = self.dims[a] - 1;
            let u = ((p[a] - self.min[a]) * self.inverse[a] - 0.5).clamp(0.0, last as f64);
            let i = (u as usize).min(last.saturating_sub(1));
            base += i * stride;
            frac[a] = u - i as f64;
            step[a] = if last > 0 { stride } else { 0 };
            stride *= self.dims[a];
        }
        let corner = |c: usize| base + (c & 1) * step[0] + ((c >> 1) & 1) * step[1] + ((c >> 2) & 1) * step[2];
        let values: [f32; 8] = std::array::from_fn(|c| field[corner(c)]);
        if values.iter().all(|v| v.is_finite()) {
            let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
            let v = |c: usize| f64::from(values[c]);
            let x0 = lerp(v(0), v(1), frac[0]);
            let x1 = lerp(v(2), v(3), frac[0]);
            let x2 = lerp(v(4), v(5), frac[0]);
            let x3 = lerp(v(6), v(7), frac[0]);
            return lerp(lerp(x0, x1, frac[1]), lerp(x2, x3, frac[1]), frac[2]);
        }
        (0..8)
            .filter(|&c| values[c].is_finite())
            .map(|c| {
                let centre = self.centre(corner(c));
                f64::from(values[c]) + (0..3).map(|a| (centre[a] - p[a]).powi(2)).sum::<f64>().sqrt()
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The route from `from` to the target: the centres of the cells the field descends through
    /// (from the cell nearest `from`), `from` first. Empty when no route leads from there.
    pub fn route(&self, from: Vec3) -> Vec<Vec3> {
        let Some(mut cell) = self.nearest_reached(from) else { return Vec::new() };
        let mut route = vec![from];
        while self.distance[cell] > 0.0 {
            let next = self
                .neighbours_of(cell)
                .map(|(n, cost)| (n, self.distance[n] + cost))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(n, _)| n)
                .filter(|&n| self.distance[n] < self.distance[cell]);
            let Some(next) = next else { break };
            cell = next;
            route.push(self.centre(cell));
        }
        route
    }

    /// The cell edges (m) per axis.
    pub fn cell_edges(&self) -> Vec3 {
        self.edge
    }

    fn centre(&self, index: usize) -> Vec3 {
        let i = [index % self.dims[0], (index / self.dims[0]) % self.dims[1], index / (self.dims[0] * self.dims[1])];
        std::array::from_fn(|a| self.min[a] + (i[a] as f64 + 0.5) * self.edge[a])
    }

    fn index_of(&self, p: Vec3) -> [usize; 3] {
        std::array::from_fn(|a| (((p[a] - self.min[a]) * self.inverse[a]).floor().max(0.0) as usize).min(self.dims[a] - 1))
    }

    /// The reached cell centre nearest `p` among its cell and the cell's neighbours.
    fn nearest_reached(&self, p: Vec3) -> Option<usize> {
        let [i, j, k] = self.index_of(p);
        let own = i + self.dims[0] * (j + self.dims[1] * k);
        std::iter::once(own)
            .chain(self.neighbours_of(own).map(|(n, _)| n))
            .filter(|&n| self.distance[n].is_finite())
            .min_by(|&a, &b| {
                let d = |n: usize| (0..3).map(|x| (self.centre(n)[x] - p[x]).powi(2)).sum::<f64>();
                d(a).total_cmp(&d(b))
            })
    }

    fn neighbour_steps(&self, vertical_cost: f64) -> Vec<(isize, [i8; 3], f32)> {
        let (sx, sy) = (1isize, self.dims[0] as isize);
        let sz = sy * self.dims[1] as isize;
        let mut steps = Vec::with_capacity(26);
        for dz in -1i8..=1 {
            for dy in -1i8..=1 {
                for dx in -1i8..=1 {
                    if (dx, dy, dz) == (0, 0, 0) {
                        continue;
                    }
                    let (x, y, z) = (f64::from(dx) * self.edge[0], f64::from(dy) * self.edge[1], f64::from(dz) * self.edge[2] * vertical_cost);
                    let length = (x * x + y * y + z * z).sqrt() as f32;
                    steps.push((isize::from(dx) * sx + isize::from(dy) * sy + isize::from(dz) * sz, [dx, dy, dz], length));
                }
            }
        }
        steps
    }

    /// The neighbours of cell `index` inside the grid, with the step's cost.
    fn neighbours_of(&self, index: usize) -> impl Iterator<Item = (usize, f32)> + '_ {
        let i = [index % self.dims[0], (index / self.dims[0]) % self.dims[1], index / (self.dims[0] * self.dims[1])];
        self.neighbours.iter().filter_map(move |&(offset, d, cost)| {
            let inside = (0..3).all(|a| {
                let n = i[a] as isize + isize::from(d[a]);
                n >= 0 && n < self.dims[a] as isize
            });
            inside.then(|| ((index as isize + offset) as usize, cost))
        })
    }

    /// Per cell, the factor on the cost of a step into it: infinite where a sphere of `radius`,
    /// less half a cell, does not fit (each obstacle blocks the cells in its box grown by that
    /// radius whose centre lies that close to it), from [`CROWDING_COST`] down to 1 as the
    /// centre's clearance beyond the radius grows to `comfort`.
    fn crowding(&self, region: &Aabb, obstacles: &[Aabb], radius: f64, comfort: f64) -> Vec<f32> {
        let half = 0.5 * self.edge.iter().copied().fold(0.0, f64::max);
        let reach = (radius - half).max(0.0);
        // The clearance beyond the radius, capped at `comfort`: first to the region's sides.
        let mut surplus: Vec<f64> = (0..self.distance.len())
            .map(|i| {
                let c = self.centre(i);
                (0..2).map(|a| (c[a] - region.min[a]).min(region.max[a] - c[a])).fold(comfort, f64::min)
            })
            .collect();
        let mut blocked = vec![false; self.distance.len()];
        for o in obstacles {
            let grown = o.inflated(reach.max(radius + comfort));
            let (lo, hi) = (self.index_of(grown.min), self.index_of(grown.max));
            for k in lo[2]..=hi[2] {
                for j in lo[1]..=hi[1] {
                    for i in lo[0]..=hi[0] {
                        let index = i + self.dims[0] * (j + self.dims[1] * k);
                        let centre = self.centre(index);
                        let d2 = o.distance_squared(centre);
                        if d2 < reach * reach || (reach == 0.0 && o.contains(centre)) {
                            blocked[index] = true;
                        }
                        surplus[index] = surplus[index].min(d2.sqrt() - radius);
                    }
                }
            }
        }
        let extra = f64::from(CROWDING_COST) - 1.0;
        surplus
            .iter()
            .zip(&blocked)
            .map(|(&s, &b)| match (b, comfort > 0.0) {
                (true, _) => f32::INFINITY,
                (false, true) => (1.0 + extra * (1.0 - s / comfort).clamp(0.0, 1.0)) as f32,
                (false, false) => 1.0,
            })
            .collect()
    }

    /// Dijkstra from the free cells within `radius` of the target horizontally, a step costing
    /// its length times the `crowding` of the cell it enters; each cell's route length follows
    /// its distance's.
    fn search(&mut self, crowding: &[f32], radius: f64, target: Vec3) {
        let mut distance = std::mem::take(&mut self.distance);
        let mut length = std::mem::take(&mut self.length);
        // Distances are non-negative, so their bit patterns order as the numbers do.
        let mut queue: BinaryHeap<Reverse<(u32, u32)>> = BinaryHeap::new();
        // At least the cell nearest the target's column, however small the radius.
        let rho = radius.max(0.5 * self.edge[0].hypot(self.edge[1]));
        let source = Aabb::new([target[0] - rho, target[1] - rho, self.min[2]], [target[0] + rho, target[1] + rho, self.min[2] + self.edge[2] * self.dims[2] as f64]);
        let (lo, hi) = (self.index_of(source.min), self.index_of(source.max));
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                for i in lo[0]..=hi[0] {
                    let index = i + self.dims[0] * (j + self.dims[1] * k);
                    let c = self.centre(index);
                    let near = (c[0] - target[0]).powi(2) + (c[1] - target[1]).powi(2) <= rho * rho;
                    if crowding[index].is_finite() && near {
                        distance[index] = 0.0;
                        length[index] = 0.0;
                        queue.push(Reverse((0, index as u32)));
                    }
                }
            }
        }
        while let Some(Reverse((bits, index))) = queue.pop() {
            let (d, index) = (f32::from_bits(bits), index as usize);
            if d > distance[index] {
                continue;
            }
            for (n, cost) in self.neighbours_of(index) {
                let candidate = d + cost * crowding[n];
                if candidate < distance[n] {
                    distance[n] = candidate;
                    length[n] = length[index] + cost;
                    queue.push(Reverse((candidate.to_bits(), n as u32)));
                }
            }
        }
        self.distance = distance;
        self.length = length;
    }
}

/// The route of the planner's sphere from the take-off point to one target location.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Route {
    pub target: Vec3,
    /// Its length (m, climbs weighted as the field's) and the straight horizontal distance.
    pub length: f64,
    pub straight: f64,
    /// Cell centres from the start to the target, for drawing.
    pub points: Vec<Vec3>,
    pub cells: [usize; 3],
    /// How long the field took to build (s).
    pub build_seconds: f64,
}

/// The route of the planner's sphere (`uav.collision_radius + planner.safety_margin`) from
/// `from` to `target` (which must be a valid target location); `None` when none leads there.
pub fn route(scenario: &Scenario, target: Vec3, from: Vec3) -> Result<Option<Route>, ScenarioError> {
    let mut planning = UavModel::with_target(scenario, target)?;
    planning.collision_radius += scenario.planner.safety_margin;
    let clock = std::time::Instant::now();
    // The shortest route, not the guide's (which keeps off the walls where it can).
    let field = planning.field(0.0);
    let build_seconds = clock.elapsed().as_secs_f64();
    let length = field.distance(from);
    let straight = (target[0] - from[0]).hypot(target[1] - from[1]);
    Ok(length.is_finite().then(|| Route { target, length: length + planning.collision_radius, straight, points: field.route(from), cells: field.dims, build_seconds }))
}

/// The route from `uav.start` to each of the scenario's target locations for the planner's
/// sphere; an error naming the first location no route reaches.
pub fn routes(scenario: &Scenario) -> Result<Vec<Route>, ScenarioError> {
    let start = scenario.uav.start;
    let r = scenario.uav.collision_radius + scenario.planner.safety_margin;
    let unreachable = |i: usize, target: Vec3| {
        ScenarioError::new(
            &scenario.scenario.name,
            format!("target.locations[{i}]"),
            format!("{target:?} cannot be reached from uav.start {start:?} by the UAV's sphere of radius {r} m (uav.collision_radius + planner.safety_margin): every way there is narrower than {:.2} m or blocked", 2.0 * r),
        )
    };
    scenario.target.locations.iter().enumerate().map(|(i, &target)| route(scenario, target, start)?.ok_or_else(|| unreachable(i, target))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boxed(min: Vec3, max: Vec3) -> Aabb {
        Aabb::new(min, max)
    }

    /// Within the field's resolution: a cell's diagonal either way, plus the 26-neighbour
    /// chords' overestimate of ~8% on routes oblique to the axes.
    fn assert_near(found: f64, expected: f64, what: &str) {
        let tolerance = 0.08 * expected + 2.0 * CELL;
        assert!((found - expected).abs() <= tolerance, "{what}: {found:.3} m, hand-computed {expected:.3} m (± {tolerance:.3})");
    }

    /// A target walled in (a door narrower than the sphere) is refused, naming it; the paper's
    /// are reached, the overflown ones by a route longer than the straight line.
    #[test]
    fn unreachable_targets_are_refused() {
        use crate::scenario::builtin;
        let mut sc = Scenario::from_toml(builtin("paper-five-obstacles").unwrap(), "five").unwrap();
        let routes = routes(&sc).unwrap();
        assert_eq!(routes.len(), 4);
        for r in &routes {
            assert!(r.length >= r.straight - 2.0 * CELL && r.points.len() > 2, "{r:?}");
        }
        // Two full-height walls close the corner of the region round (5.0, 6.0).
        let walls = "[[obstacles]]\nname = \"W1\"\nmin = [4.0, 5.2, 0.0]\nmax = [6.0, 5.3, 2.2]\n[[obstacles]]\nname = \"W2\"\nmin = [4.0, 5.2, 0.0]\nmax = [4.1, 7.5, 2.2]";
        let text = format!("{}\n{walls}", builtin("paper-five-obstacles").unwrap());
        sc = Scenario::from_toml(&text, "walled").unwrap();
        let e = super::routes(&sc).unwrap_err();
        assert_eq!(e.field, "target.locations[3]");
        assert!(e.problem.contains("[5.0, 6.0, 0.15]") && e.problem.contains("radius 0.3"), "{}", e.problem);
    }

    #[test]
    fn open_room_is_the_straight_line_less_the_radius() {
        let region = boxed([0.0, 0.0, 0.0], [6.0, 4.0, 2.0]);
        let g = Geodesic::new(&region, &[], 0.3, [5.0, 2.0, 0.1], 1.0, 0.0);
        // Along an axis the field is exact to the cell: 4 m less the source disc's 0.3 m.
        assert_near(g.distance([1.0, 2.0, 1.0]), 3.7, "along x");
        assert!((g.distance([1.0, 2.0, 1.0]) - 3.7).abs() < 0.1);
    }

    /// An L-shaped corridor: from the end of one arm to the end of the other the route turns
    /// the inner corner (the sphere's centre keeps `r` from the inner walls).
    #[test]
    fn l_shaped_corridor() {
        // Region 4 × 4; the corridor is the strip x ∈ [0, 1] (up) and y ∈ [3, 4] (across): one
        // full-height block fills the rest.
        let region = boxed([0.0, 0.0, 0.0], [4.0, 4.0, 2.0]);
        let block = boxed([1.0, -1.0, -1.0], [5.0, 3.0, 3.0]);
        let r = 0.3;
        let g = Geodesic::new(&region, &[block], r, [3.5, 3.5, 0.0], 1.0, 0.0);
        // The inner corner (1, 3) grown by r: up beside the wall to (0.7, 3.0), a quarter
        // circle of radius r round the corner to (1.0, 3.3), then on to the target disc.
        let leg = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        let expected = leg([0.5, 0.5], [0.7, 3.0]) + r * std::f64::consts::FRAC_PI_2 + leg([1.0, 3.3], [3.5, 3.5]) - r;
        assert_near(g.distance([0.5, 0.5, 1.0]), expected, "L-shaped corridor");
        // Much longer than the straight line through the block.
        let straight = (3.0f64.powi(2) * 2.0).sqrt() - r;
        assert!(g.distance([0.5, 0.5, 1.0]) > straight + 1.0);
    }

    /// A full-height wall across the room with one door: the route goes through the door.
    #[test]
    fn wall_with_one_door() {
        let region = boxed([0.0, 0.0, 0.0], [6.0, 6.0, 2.0]);
        // Wall at y ∈ [2.9, 3.1], door x ∈ [4.5, 5.5].
        let left = boxed([0.0, 2.9, 0.0], [4.5, 3.1, 2.0]);
        let right = boxed([5.5, 2.9, 0.0], [6.0, 3.1, 2.0]);
        let (r, start, target) = (0.3, [1.0, 1.0, 1.0], [1.0, 5.0, 0.0]);
        let g = Geodesic::new(&region, &[left, right], r, target, 1.0, 0.0);
        // Through the door's centre (5.0, 3.0) (it is 1 m wide, the sphere 0.6 m: the route may
        // pass 0.2 m off-centre, a shortcut of a few cm): two straight legs, less the disc.
        let leg = |a: Vec3, b: Vec3| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        let door = [4.8, 3.0, 1.0];
        let expected = leg(start, door) + leg(door, target) - r;
        assert_near(g.distance(start), expected, "wall with one door");
        // The route passes through the door.
        let route = g.route(start);
        assert!(route.iter().any(|p| (p[1] - 3.0).abs() < 0.1 && p[0] > 4.5 && p[0] < 5.5), "{route:?}");
    }

    /// With comfort the guide's route keeps off the wall where it has room: through the middle
    /// of a door 1.4 m wide (the shortest route grazes its near edge at the radius), and along a
    /// corridor's middle.
    #[test]
    fn the_guide_keeps_off_the_walls_where_it_has_room() {
        let region = boxed([0.0, 0.0, 0.0], [6.0, 6.0, 2.0]);
        // Wall at y ∈ [2.9, 3.1], door x ∈ [3.3, 4.7]; start and target left of the door.
        let walls = [boxed([0.0, 2.9, 0.0], [3.3, 3.1, 2.0]), boxed([4.7, 2.9, 0.0], [6.0, 3.1, 2.0])];
        let (r, start, target) = (0.3, [1.0, 1.0, 1.0], [1.0, 5.0, 0.0]);
        let x_in_door = |g: &Geodesic| g.route(start).iter().find(|p| (p[1] - 3.0).abs() < 0.06).map(|p| p[0]).unwrap();
        let shortest = Geodesic::new(&region, &walls, r, target, 1.0, 0.0);
        assert!(x_in_door(&shortest) < 3.3 + r + 2.0 * CELL, "the shortest route grazes the door's edge: x {}", x_in_door(&shortest));
        let guide = Geodesic::new(&region, &walls, r, target, 1.0, COMFORT);
        let x = x_in_door(&guide);
        assert!(x >= 3.3 + r + COMFORT - CELL && x <= 4.7 - r - COMFORT + CELL, "the guide passes the door's middle 0.8 m: x {x}");
        // Its cost is the length where it keeps the comfort, more where it cannot.
        assert!(guide.distance(start) > shortest.distance(start));
        assert!(guide.distance(start) < f64::from(CROWDING_COST) * shortest.distance(start));
        // Its length is between the shortest route's and its own cost; without comfort the
        // length is the distance.
        assert!(guide.length(start) > shortest.distance(start) + 0.3, "{} vs {}", guide.length(start), shortest.distance(start));
        assert!(guide.length(start) < guide.distance(start));
        assert!((shortest.length(start) - shortest.distance(start)).abs() < 1e-4);
    }

    /// A low box across a narrow room: going round it is impossible, flying over it is the
    /// route (up, across, and the target disc reached at any altitude).
    #[test]
    fn low_box_is_overflown() {
        let region = boxed([0.0, 0.0, 0.0], [2.0, 6.0, 2.5]);
        // A box 0.8 m high across the whole width, y ∈ [2.5, 3.5].
        let low = boxed([0.0, 2.5, 0.0], [2.0, 3.5, 0.8]);
        let (r, start, target) = (0.3, [1.0, 1.0, 0.7], [1.0, 5.0, 0.0]);
        let g = Geodesic::new(&region, &[low], r, target, 1.0, 0.0);
        // The centre must clear the box's top edge by r: up from 0.7 to 1.1 while closing in on
        // the box, over the edge's rounded corner, then down is not needed (the disc is at any
        // altitude). Shortest: straight to the point (1, 2.5 − …) is within the tolerance of
        // the polyline start → (y 2.5, z 1.1) → (y 3.5, z 1.1) → (y 4.7).
        let climb = ((2.5 - 1.0f64).powi(2) + (1.1 - 0.7f64).powi(2)).sqrt();
        let expected = climb + 1.0 + (5.0 - r - 3.5);
        assert_near(g.distance(start), expected, "overflying a low box");
        // The route goes over it.
        assert!(g.route(start).iter().filter(|p| p[1] > 2.5 && p[1] < 3.5).all(|p| p[2] >= 1.05));
    }

    /// A low box in a wide room: overflying is shorter than going round; when climbing costs
    /// twenty times its height (the 0.4 m climb then counts 8 m) the route goes round.
    #[test]
    fn low_box_shorter_to_overfly_than_to_go_round() {
        let region = boxed([0.0, 0.0, 0.0], [8.0, 6.0, 2.5]);
        let low = boxed([1.0, 2.5, 0.0], [7.0, 3.5, 0.8]);
        let (r, start, target) = (0.3, [4.0, 1.0, 0.7], [4.0, 5.0, 0.0]);
        let over = Geodesic::new(&region, &[low], r, target, 1.0, 0.0);
        let climb = ((2.5 - 1.0f64).powi(2) + 0.4f64.powi(2)).sqrt();
        assert_near(over.distance(start), climb + 1.0 + (1.5 - r), "over");
        // Round the end: to the corner (0.7, 2.5) beside the box's end, along it, and on.
        let round = Geodesic::new(&region, &[low], r, target, 20.0, 0.0);
        let leg = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        let expected = leg([4.0, 1.0], [0.7, 2.5]) + 1.0 + leg([0.7, 3.5], [4.0, 5.0]) - r;
        assert_near(round.distance(start), expected, "round, when climbing is dear");
        assert!(round.distance(start) > over.distance(start) + 3.0);
        assert!(round.route(start).iter().all(|p| p[2] < 1.0), "the route stays low");
    }

    /// A target the sphere cannot reach (behind a wall with a door narrower than the sphere)
    /// has no route; one just wide enough has.
    #[test]
    fn narrow_doors() {
        let region = boxed([0.0, 0.0, 0.0], [6.0, 6.0, 2.0]);
        let wall = |door: f64| [boxed([0.0, 2.9, 0.0], [3.0 - door / 2.0, 3.1, 2.0]), boxed([3.0 + door / 2.0, 2.9, 0.0], [6.0, 3.1, 2.0])];
        let closed = Geodesic::new(&region, &wall(0.45), 0.3, [3.0, 5.0, 0.0], 1.0, 0.0);
        assert!(closed.distance([3.0, 1.0, 1.0]).is_infinite());
        assert!(closed.route([3.0, 1.0, 1.0]).is_empty());
        let open = Geodesic::new(&region, &wall(0.61), 0.3, [3.0, 5.0, 0.0], 1.0, 0.0);
        assert_near(open.distance([3.0, 1.0, 1.0]), 4.0 - 0.3, "through a door just wide enough");
    }
}
