//! The model's equations and rules against hand-computed values.

use super::*;
use crate::rng::seeded;
use crate::scenario::builtin;

const FORWARD: ActionId = 0;
const BACKWARD: ActionId = 1;
const ROLL_LEFT: ActionId = 2;
const UP: ActionId = 4;
const DOWN: ActionId = 5;
const HOVER: ActionId = 6;
const DEG: f64 = std::f64::consts::PI / 180.0;

fn scenario(name: &str) -> Scenario {
    Scenario::from_toml(builtin(name).unwrap(), name).unwrap()
}

fn five() -> UavModel {
    UavModel::new(&scenario("paper-five-obstacles"), 3).unwrap()
}

fn four() -> UavModel {
    UavModel::new(&scenario("paper-four-obstacles-tags"), 0).unwrap()
}

/// The scenario's model with the paper's independent odometry error (Section 4.5).
fn paper_model(name: &str, target: usize) -> UavModel {
    let mut sc = scenario(name);
    sc.planner.odometry_model = crate::scenario::OdometryModel::Independent;
    UavModel::new(&sc, target).unwrap()
}

fn at(position: Vec3) -> UavState {
    UavState::at_rest(position, 90.0 * DEG, [5.0, 6.0, 0.15])
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() < tol
}

// Sum of the interval means of the default velocity table: total 8.632 minus (0 + 1) / 2.
const VELOCITY_AREA: f64 = 8.132;

#[test]
fn forward_from_rest_follows_the_step_response() {
    let m = five();
    let (s, event) = m.fly(&at([3.0, 0.55, 0.7]), FORWARD, 0.0);
    assert_eq!(event, Event::None);
    // Heading 90°: forward is +y. Δy = V_f*·dt·Σ mean response = 0.6·0.1·8.132 = 0.48792.
    assert!(close(s.position[1] - 0.55, 0.6 * 0.1 * VELOCITY_AREA, 1e-12), "{:?}", s.position);
    assert!(close(s.position[0], 3.0, 1e-12));
    assert!(close(s.position[2], 0.7, 1e-12));
    assert!(close(s.forward_velocity, 0.6, 1e-12));
    // Steady state: Equation (2) with V·Δt exactly.
    let (s2, _) = m.fly(&s, FORWARD, 0.0);
    assert!(close(s2.position[1] - s.position[1], 0.6, 1e-12));
}

#[test]
fn command_change_applies_the_transient() {
    let m = five();
    let mut s = at([3.0, 0.0, 0.7]);
    s.forward_velocity = -0.3;
    let (s2, _) = m.fly(&s, BACKWARD, 0.0);
    // Δy = −0.3·1.0 + (−0.6 + 0.3)·0.1·8.132 = −0.54396 (8.132: the velocity table's interval
    // means summed).
    assert!(close(s2.position[1], -0.54396, 1e-12), "{:?}", s2.position);
    assert!(close(s2.forward_velocity, -0.6, 1e-12));
}

/// A reversal (a step of twice the largest speed) follows `step_response.velocity_reversal`,
/// whose interval means sum to 6.913; a step of 1.5 times it, half way between the tables.
#[test]
fn a_reversal_follows_its_own_response() {
    let m = five();
    let mut s = at([3.0, 0.0, 0.7]);
    s.forward_velocity = 0.6;
    let (s2, _) = m.fly(&s, BACKWARD, 0.0);
    // Δy = 0.6·1.0 − 1.2·0.1·6.913 = −0.22956; the reversal table ends at 1.004.
    assert!(close(s2.position[1], -0.22956, 1e-12), "{:?}", s2.position);
    assert!(close(s2.forward_velocity, 0.6 - 1.2 * 1.004, 1e-12));
    s.forward_velocity = 0.3;
    let (s3, _) = m.fly(&s, BACKWARD, 0.0);
    // Δy = 0.3 − 0.9·0.1·(8.132 + 6.913)/2 = −0.377025.
    assert!(close(s3.position[1], -0.377025, 1e-12), "{:?}", s3.position);
    assert!(close(s3.forward_velocity, 0.3 - 0.9 * 1.002, 1e-12));
}

#[test]
fn lateral_and_vertical_actions() {
    let m = five();
    let (s, _) = m.fly(&at([3.0, 0.55, 0.7]), ROLL_LEFT, 0.0);
    // Roll left at heading 90°: the body's left is −x.
    assert!(close(s.position[0], 3.0 - 0.48792, 1e-12) && close(s.position[1], 0.55, 1e-12), "{:?}", s.position);
    let (s, _) = m.fly(&at([3.0, 0.55, 0.7]), UP, 0.0);
    // z₀ + Δz*·r_z(1 s) = 0.7 + 0.3·1.009: the altitude loop is still 0.9% over at the end.
    assert!(close(s.position[2], 1.0027, 1e-12));
    assert_eq!(s.position[..2], [3.0, 0.55]);
    let (s, _) = m.fly(&at([3.0, 0.55, 0.7]), HOVER, 0.0);
    assert_eq!(s.position, [3.0, 0.55, 0.7]);
}

#[test]
fn heading_deviation_rotates_the_displacement() {
    let m = five();
    let mut s = at([3.0, 0.0, 0.7]);
    s.forward_velocity = 0.6;
    let (s2, _) = m.fly(&s, FORWARD, 2.0 * DEG);
    // Equation (2) with Ψ + σ = 92°: Δx = 0.6·cos 92° = −0.020940, Δy = 0.6·sin 92° = 0.599635.
    assert!(close(s2.position[0] - 3.0, -0.020_940, 1e-6), "{:?}", s2.position);
    assert!(close(s2.position[1], 0.599_635, 1e-6));
    assert!(close(s2.heading, 92.0 * DEG, 1e-12));
    // The heading loop pulls back to the reference over the next action.
    let (s3, _) = m.fly(&s2, FORWARD, 0.0);
    assert!(close(s3.heading, 90.0 * DEG, 1e-12));
}

#[test]
fn large_heading_change_uses_the_heading_response() {
    let mut sc = scenario("paper-five-obstacles");
    sc.actions.list[HOVER].heading_deg = 0.0;
    let m = UavModel::new(&sc, 0).unwrap();
    let (s, _) = m.fly(&at([3.0, 0.55, 0.7]), HOVER, 0.0);
    assert!(close(s.heading, 0.0, 1e-12));
    // Moving forward while turning from 90° to 0°: with the velocity at steady state, the path
    // integrates cos/sin of the heading response; check against a fine numerical quadrature.
    let mut start = at([3.0, 0.55, 0.7]);
    start.forward_velocity = 0.6;
    sc.actions.list[FORWARD].heading_deg = 0.0;
    let m = UavModel::new(&sc, 0).unwrap();
    let (s, _) = m.fly(&start, FORWARD, 0.0);
    let table = &sc.step_response.heading;
    let expected: (f64, f64) = (0..10).fold((0.0, 0.0), |acc, k| {
        let h = 90.0 * DEG - 90.0 * DEG * 0.5 * (table[k] + table[k + 1]);
        (acc.0 + 0.06 * h.cos(), acc.1 + 0.06 * h.sin())
    });
    assert!(close(s.position[0] - 3.0, expected.0, 1e-12) && close(s.position[1] - 0.55, expected.1, 1e-12));
}

#[test]
fn camera_footprint_at_several_altitudes() {
    let m = five();
    for (z, w, h, shift) in [(0.7, 0.672, 0.392, 0.15792), (1.0, 0.96, 0.56, 0.2256), (1.6, 1.536, 0.896, 0.36096)] {
        let fp = m.footprint(&at([3.0, 1.0, z]));
        assert!(close(2.0 * fp.half_width, w, 1e-12) && close(2.0 * fp.half_height, h, 1e-12), "z = {z}");
        // Heading 90°: the shift is along +y.
        assert!(close(fp.center[0], 3.0, 1e-12) && close(fp.center[1], 1.0 + shift, 1e-12), "z = {z}");
    }
    let corners = m.footprint(&at([0.0, 0.0, 1.0])).corners();
    // Front-left corner: ahead by shift + h/2 = 0.5056, left (−x) by w/2 = 0.48.
    assert!(close(corners[0][0], -0.48, 1e-12) && close(corners[0][1], 0.5056, 1e-12));
}

/// `footprint_height = "above_target"`: the footprint at the target's plane, sized from the
/// UAV's height above the target, (z_a − z_t)·α.
#[test]
fn camera_footprint_above_the_target() {
    let mut sc = scenario("paper-five-obstacles");
    assert_eq!(sc.observation.down_camera.footprint_height, crate::scenario::FootprintHeight::Altitude);
    sc.observation.down_camera.footprint_height = crate::scenario::FootprintHeight::AboveTarget;
    let m = UavModel::new(&sc, 3).unwrap();
    // Target at z = 0.15: at z_a = 1.0 the height is 0.85: 0.85·0.96 = 0.816 wide,
    // 0.85·0.56 = 0.476 high, centred 0.85·0.2256 = 0.19176 ahead.
    let mut s = at([3.0, 1.0, 1.0]);
    s.target[2] = 0.15;
    let fp = m.footprint(&s);
    assert!(close(2.0 * fp.half_width, 0.816, 1e-12) && close(2.0 * fp.half_height, 0.476, 1e-12), "{fp:?}");
    assert!(close(fp.center[0], 3.0, 1e-12) && close(fp.center[1], 1.19176, 1e-12), "{fp:?}");
    // The front edge is at 1.19176 + 0.238 = 1.42976: a target at y = 1.45 is out of view, in
    // view with the altitude's footprint (front edge 1.5056).
    s.target = [3.0, 1.45, 0.15];
    assert_eq!(m.target_image_cell(&s), None);
    assert_eq!(five().target_image_cell(&s), Some([1, 0]));
    s.target = [3.0, 1.42, 0.15];
    assert_eq!(m.target_image_cell(&s), Some([1, 0]));
    // The centre of image cell [1, 1] lies on the target's plane.
    assert!(close(m.image_cell_center(&s, [1, 1])[2], 0.15, 1e-12));
}

#[test]
fn target_in_view_and_its_image_cell() {
    let m = five();
    let mut s = at([3.0, 1.0, 1.0]);
    // Footprint centre (3.0, 1.2256), 0.96 wide (x), 0.56 high (y).
    s.target = [3.0, 1.2256, 0.15];
    assert_eq!(m.target_image_cell(&s), Some([1, 1]));
    s.target = [2.6, 1.45, 0.15]; // left (−x) and front (+y) of centre
    assert_eq!(m.target_image_cell(&s), Some([0, 0]));
    s.target = [3.4, 1.0, 0.15]; // right and rear
    assert_eq!(m.target_image_cell(&s), Some([2, 2]));
    s.target = [3.0, 1.6, 0.15]; // beyond the front edge (1.5056)
    assert_eq!(m.target_image_cell(&s), None);
    s.target = [3.5, 1.2256, 0.15]; // beyond the right edge (3.48)
    assert_eq!(m.target_image_cell(&s), None);
}

#[test]
fn an_obstacle_between_the_camera_and_the_target_hides_it() {
    // From (3, 1, 1) the target at the footprint's centre (3, 1.2256, 0.15): the line of sight
    // leaves the slab 1.1 ≤ y ≤ 1.15 at t = 0.15/0.2256, z = 1 − 0.665·0.85 = 0.435.
    let with_box = |height: f64| {
        let mut sc = scenario("paper-five-obstacles");
        sc.obstacles.push(crate::scenario::Obstacle { name: "box".into(), min: [2.5, 1.1, 0.0], max: [3.5, 1.15, height], tags: vec![] });
        UavModel::new(&sc, 3).unwrap()
    };
    let mut s = at([3.0, 1.0, 1.0]);
    s.target = [3.0, 1.2256, 0.15];
    let (low, high) = (with_box(0.42), with_box(0.45));
    assert_eq!(low.target_image_cell(&s), Some([1, 1]), "seen over a box below the line");
    assert_eq!(high.target_image_cell(&s), None, "hidden by one above it");
    // The detection reward and the episode's end follow what the camera sees.
    let hover = |m: &UavModel| m.step(&s, HOVER, &mut seeded(1)).unwrap();
    assert!(hover(&low).terminal && hover(&low).reward == 300.0);
    assert!(!hover(&high).terminal && hover(&high).observation.target.is_none());
}

#[test]
fn camera_angles_and_image_cells() {
    let m = five();
    // At z = 1 the footprint is 0.96 × 0.56 m around its centre. The target 0.4 m right of and
    // 0.2256 m behind the centre (the [2, 2] case above) is at angles atan(0.4), atan(0.2256).
    assert_eq!(m.image_cell_of_angles([0.4f64.atan(), 0.2256f64.atan()]), Some([2, 2]));
    assert_eq!(m.image_cell_of_angles([-(0.4f64.atan()), -(0.2f64.atan())]), Some([0, 0]));
    assert_eq!(m.image_cell_of_angles([0.0, 0.0]), Some([1, 1]));
    assert_eq!(m.image_cell_of_angles([0.5f64.atan(), 0.0]), None, "beyond the right edge (0.48)");
    // Cell [0, 2]'s centre: (1/6 − 1/2)·0.96 = −0.32 across, (5/6 − 1/2)·0.56 = 0.18667 along.
    let [ax, ay] = m.image_cell_angles([0, 2]).unwrap();
    assert!(close(ax.tan(), -0.32, 1e-12) && close(ay.tan(), 0.56 / 3.0, 1e-12));
    for cell in [[0, 0], [1, 2], [2, 1]] {
        assert_eq!(m.image_cell_of_angles(m.image_cell_angles(cell).unwrap()), Some(cell));
    }
    assert!(m.image_cell_angles([3, 0]).unwrap_err().contains("outside the 3 × 3 image grid"));
    assert!(m.image_cell_angles([0, 99]).is_err());
}

#[test]
fn tag_centers() {
    let m = four();
    let c = m.tag_center(1).expect("T1 has tag 1");
    assert!(close(c[0], 3.0, 1e-12) && close(c[1], 1.9, 1e-12) && close(c[2], 0.8, 1e-12));
    assert_eq!(m.tag_center(99), None);
}

#[test]
fn tag_visibility() {
    let m = four();
    // T1's tag at (3.0, 1.9, 0.8) on the −y face.
    assert_eq!(m.visible_tag(&at([3.0, 0.55, 0.7])), None, "1.35 m away: out of range");
    assert_eq!(m.visible_tag(&at([3.0, 1.15, 0.7])), Some(1));
    let mut away = at([3.0, 1.15, 0.7]);
    away.heading = -90.0 * DEG;
    assert_eq!(m.visible_tag(&away), None, "camera facing away");
    assert_eq!(m.visible_tag(&at([2.4, 1.5, 0.7])), None, "outside the horizontal field of view");
    assert_eq!(m.visible_tag(&at([3.0, 1.3, 1.6])), None, "outside the vertical field of view");
    // T2's tag at (1.5, −1.5, 0.8) is seen from below it in y.
    assert_eq!(m.visible_tag(&at([1.5, -2.2, 0.8])), Some(2));
}

#[test]
fn tag_hidden_behind_another_obstacle() {
    let mut sc = scenario("paper-four-obstacles-tags");
    sc.obstacles.push(crate::scenario::Obstacle { name: "screen".into(), min: [2.5, 1.45, 0.0], max: [3.5, 1.55, 2.2], tags: vec![] });
    let m = UavModel::new(&sc, 0).unwrap();
    assert_eq!(m.visible_tag(&at([3.0, 1.0, 0.7])), None);
}

#[test]
fn collision_stops_the_flight() {
    let m = four();
    let (s, event) = m.fly(&at([3.0, 1.15, 0.7]), FORWARD, 0.0);
    assert_eq!(event, Event::Collision);
    // T1's face is at y = 1.9; the collision sphere (0.3 m) stops the UAV short of y = 1.6.
    assert!(s.position[1] < 1.6 && s.position[1] > 1.15, "{:?}", s.position);
    assert_eq!((s.forward_velocity, s.lateral_velocity), (0.0, 0.0));
    assert_eq!(m.outcome(&s, event), (-70.0, true));
    assert!(m.collides([3.0, 1.65, 0.7]) && !m.collides([3.0, 1.55, 0.7]));
    // Low obstacles can be flown over: A-low is 0.8 m high, so 1.3 m clears it by 0.5 m.
    let five = five();
    assert!(five.collides([1.0, 2.3, 1.0]) && !five.collides([1.0, 2.3, 1.3]));
}

#[test]
fn leaving_the_region() {
    let m = four();
    let (s, event) = m.fly(&at([3.0, -2.6, 0.7]), BACKWARD, 0.0);
    assert_eq!(event, Event::OutOfRegion);
    assert!(m.in_region(s.position));
    assert_eq!(m.outcome(&s, event), (-70.0, true));
}

#[test]
fn rewards_of_table_2() {
    let m = five();
    let mut rng = seeded(1);
    let step = m.step(&at([3.0, 0.55, 0.7]), HOVER, &mut rng).unwrap();
    assert_eq!((step.reward, step.terminal), (-2.0, false));
    let mut s = at([3.0, 0.55, 0.7]);
    s.target = [3.0, 0.72, 0.15];
    let step = m.step(&s, HOVER, &mut rng).unwrap();
    assert_eq!((step.reward, step.terminal), (300.0, true));
    assert_eq!(step.observation.target, Some([1, 1]));
    assert_eq!(m.reward_range(), (-70.0, 300.0));
    assert_eq!(m.discount(), 0.97);
}

/// The runtime ends a mission at the first control tick with the target in view: the model
/// counts a target crossed in the middle of an action as detected too.
#[test]
fn a_target_crossed_within_an_action_is_detected() {
    // The paper's odometry model: the drift model moves the flight by its biases afterwards.
    let m = paper_model("paper-five-obstacles", 3);
    // Forward at steady state from y = 0.55 to y = 1.15 at z = 0.7: the footprint (0.392 m
    // high, centred 0.15792 ahead) spans y ∈ [0.51192, 0.90392] at the start and
    // [1.11192, 1.50392] at the end. A target at y = 1.0 is in view at neither, but while the
    // UAV is between y = 1.0 − 0.15792 − 0.196 = 0.64608 and 1.0 − 0.15792 + 0.196 = 1.03808.
    let mut s = at([3.0, 0.55, 0.7]);
    s.forward_velocity = 0.6;
    s.target = [3.0, 1.0, 0.15];
    let (end, event) = m.fly(&s, FORWARD, 0.0);
    assert_eq!(event, Event::None);
    assert!(close(end.position[1], 1.15, 1e-12) && m.target_image_cell(&end).is_none());
    let mut rng = seeded(2);
    let step = m.step(&s, FORWARD, &mut rng).unwrap();
    assert_eq!((step.reward, step.terminal), (300.0, true), "{step:?}");
    // The flight stops at the first interval end (every 0.06 m) with the target in view:
    // y = 0.55 + 0.06·2 = 0.67 (less 3e-5 for the sampled heading deviation), whose
    // footprint's front edge is 1.02392; the target is in the image's front row.
    assert!(close(step.state.position[1], 0.67, 1e-3), "{:?}", step.state.position);
    assert_eq!(step.observation.target, Some([1, 0]));
    // Without a detection that ends the mission the model keeps the end-of-action rule.
    let mut sc = scenario("paper-five-obstacles");
    sc.terminal.detection = false;
    let m = UavModel::new(&sc, 3).unwrap();
    let step = m.step(&s, FORWARD, &mut rng).unwrap();
    assert_eq!((step.reward, step.terminal), (-2.0, false));
}

#[test]
fn terminal_outcomes_are_a_scenario_setting() {
    let mut sc = scenario("paper-five-obstacles");
    sc.terminal.detection = false;
    let m = UavModel::new(&sc, 0).unwrap();
    let mut s = at([3.0, 0.55, 0.7]);
    s.target = [3.0, 0.72, 0.15];
    assert_eq!(m.outcome(&s, Event::None), (300.0, false));
}

#[test]
fn odometry_noise_matches_its_cell_probabilities() {
    let m = paper_model("paper-five-obstacles", 3);
    let s = at([3.15, 0.55, 0.7]);
    let mut rng = seeded(2);
    let n = 100_000;
    let mut counts = std::collections::HashMap::new();
    for _ in 0..n {
        *counts.entry(m.observe(&s, &mut rng)).or_insert(0usize) += 1;
    }
    let mut total_p = 0.0;
    for (o, c) in &counts {
        let p = m.observation_probability(&s, HOVER, o).unwrap().unwrap();
        total_p += p;
        let sd = (p * (1.0 - p) / n as f64).sqrt();
        assert!((*c as f64 / n as f64 - p).abs() < 5.0 * sd + 1e-4, "{o:?}: {c} vs p = {p}");
    }
    assert!(total_p > 0.999, "the observed cells carry almost all the mass: {total_p}");
    // x = 3.15 is the centre of cell 10 (3.0..3.3): P(|N(0, 0.15²)| < 0.15) = 0.6827.
    let x_cells: usize = counts.iter().filter(|(o, _)| o.cell[0] == 10).map(|(_, c)| c).sum();
    assert!(close(x_cells as f64 / n as f64, 0.6827, 0.005));
}

#[test]
fn tag_fix_shrinks_the_error() {
    let m = paper_model("paper-four-obstacles-tags", 0);
    let s = at([3.15, 1.15, 0.7]);
    let mut rng = seeded(3);
    for _ in 0..1000 {
        let o = m.observe(&s, &mut rng);
        assert_eq!(o.tag, Some(1));
        assert_eq!(o.cell[0], 10, "sd 0.03 m keeps x = 3.15 inside 3.0..3.3 (5 sd) with overwhelming probability");
    }
    // The likelihood knows which mode applies: a tag-less observation of this state is impossible.
    let o = UavObservation { cell: [10, 3, 2], tag: None, target: None };
    assert_eq!(m.observation_probability(&s, HOVER, &o).unwrap(), Some(0.0));
}

#[test]
fn initial_belief_is_equation_1() {
    let m = paper_model("paper-five-obstacles", 3);
    let mut rng = seeded(4);
    let n = 20_000;
    let states: Vec<UavState> = (0..n).map(|_| m.sample_initial_state(&mut rng).unwrap()).collect();
    let mean = |f: &dyn Fn(&UavState) -> f64| states.iter().map(f).sum::<f64>() / n as f64;
    let sd = |f: &dyn Fn(&UavState) -> f64, mu: f64| (states.iter().map(|s| (f(s) - mu).powi(2)).sum::<f64>() / n as f64).sqrt();
    let x = |s: &UavState| s.position[0];
    let y = |s: &UavState| s.position[1];
    let tx = |s: &UavState| s.target[0];
    let (mx, my, mt) = (mean(&x), mean(&y), mean(&tx));
    assert!(close(mx, 3.0, 0.01) && close(my, 0.55, 0.01), "{mx} {my}");
    assert!(close(sd(&x, mx), 0.25, 0.01) && close(sd(&y, my), 0.25, 0.01));
    assert!(close(mt, 5.0, 0.01) && close(sd(&tx, mt), 0.25, 0.01));
    assert!(states.iter().all(|s| s.target[2] == 0.15 && s.forward_velocity == 0.0));
    // Under the drift model the dead reckoning reads the take-off point after the hover, and the
    // vehicle is off it by the hover's drift: 0.003 m/s for 5 s and the flow's white noise,
    // √((0.003 · 5)² + 0.05² · 5 / 100) = 0.0187 m per axis.
    let m = five();
    let drifted: Vec<UavState> = (0..n).map(|_| m.sample_initial_state(&mut rng).unwrap()).collect();
    assert!(drifted.iter().all(|s| close(odometry::estimated_position(s)[0], 3.0, 1e-12) && close(odometry::estimated_position(s)[1], 0.55, 1e-12)));
    for axis in 0..2 {
        let mu = drifted.iter().map(|s| s.position[axis]).sum::<f64>() / n as f64;
        let spread = (drifted.iter().map(|s| (s.position[axis] - mu).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!(close(spread, 0.0187, 0.0005), "axis {axis}: {spread}");
    }
}

#[test]
fn same_seed_same_trajectory() {
    let m = four();
    let run = |seed| {
        let mut rng = seeded(seed);
        let mut s = m.sample_initial_state(&mut rng).unwrap();
        let mut out = vec![];
        for a in [FORWARD, FORWARD, BACKWARD, BACKWARD, ROLL_LEFT, HOVER] {
            let step = m.step(&s, a, &mut rng).unwrap();
            out.push((step.state.position, step.observation, step.reward));
            s = step.state;
        }
        out
    };
    assert_eq!(run(9), run(9));
    assert_ne!(run(9), run(10));
}

#[test]
fn invalid_action_is_an_error() {
    let m = five();
    let mut rng = seeded(1);
    assert_eq!(m.step(&at([3.0, 0.55, 0.7]), 7, &mut rng).unwrap_err(), ModelError::InvalidAction { action: 7, num_actions: 7 });
}

#[test]
fn target_choice_is_checked() {
    let sc = scenario("paper-five-obstacles");
    assert!(UavModel::new(&sc, 4).unwrap_err().problem.contains("no number 4"));
    assert!(UavModel::with_target(&sc, [f64::NAN, 0.0, 0.0]).is_err());
    // As for target.locations in the file: a target inside an obstacle (here `B-pillar`) is refused.
    let e = UavModel::with_target(&sc, [3.0, 2.4, 0.5]).unwrap_err();
    assert_eq!(e.field, "target");
    assert!(e.problem.contains("inside obstacle `B-pillar`"), "{e}");
    assert_eq!(UavModel::new(&sc, 1).unwrap().target_mean(), [1.0, 6.5, 0.15]);
}

#[test]
fn closed_form_flight_equals_the_interval_by_interval_flight() {
    // The five-obstacle hall has room around (3, -1.5); a region of exactly that hall forces the
    // interval loop when the swept box reaches a wall, so compare the two paths on one start.
    let open = five();
    let mut tight = scenario("paper-five-obstacles");
    tight.region.min[1] = -1.7;
    let tight = UavModel::new(&tight, 0).unwrap();
    let mut rng = seeded(11);
    for _ in 0..200 {
        let mut s = at([3.0, -0.9, 0.7]);
        s.heading = (90.0 + 6.0 * (rng::uniform(&mut rng) - 0.5)) * DEG;
        s.forward_velocity = 1.2 * (rng::uniform(&mut rng) - 0.5);
        s.lateral_velocity = 1.2 * (rng::uniform(&mut rng) - 0.5);
        let action = rng::index(&mut rng, 7);
        let deviation = 4.0 * (rng::uniform(&mut rng) - 0.5) * DEG;
        let (a, ea) = open.fly(&s, action, deviation);
        let (b, eb) = tight.fly(&s, action, deviation);
        if eb == Event::None {
            assert_eq!(ea, eb);
            for i in 0..3 {
                assert!(close(a.position[i], b.position[i], 1e-10), "{:?} vs {:?}", a.position, b.position);
            }
            assert_eq!((a.heading, a.forward_velocity), (b.heading, b.forward_velocity));
        }
    }
}

/// The optimistic value of reaching the target `route` metres away (straight from `s`'s
/// camera footprint): moves at −2 until the footprint is over it, then +300.
fn flight_value(m: &UavModel, route: f64) -> f64 {
    let reach = 0.7 * (0.2256 + 0.5 * (0.96f64.powi(2) + 0.56f64.powi(2)).sqrt());
    let steps = ((route - reach).max(0.0) / 0.6).ceil().max(1.0);
    let gamma: f64 = m.discount();
    -2.0 * (1.0 - gamma.powf(steps - 1.0)) / (1.0 - gamma) + 300.0 * gamma.powf(steps - 1.0)
}

#[test]
fn heuristic_is_the_straight_flight_value_in_the_open() {
    let m = UavModel::new(&scenario("paper-five-obstacles"), 2).unwrap();
    let s = UavState::at_rest([3.0, 0.55, 0.7], 90.0 * DEG, [5.0, 1.0, 0.15]);
    // Distance to (5, 1) is 2.0500 m; the footprint reaches 0.7·(0.2256 + ½·√(0.96² + 0.56²))
    // = 0.5469 m; 1.5031 m at 0.6 m per action is 3 actions: 2 moves at −2, then +300.
    let gamma: f64 = 0.97;
    let expected = -2.0 * (1.0 + gamma) + 300.0 * gamma.powi(2);
    let v = m.heuristic_value(&s).unwrap().unwrap();
    assert!((v - expected).abs() < 1e-9, "{v} vs {expected}");
    assert!((flight_value(&m, 2.05) - expected).abs() < 1e-9);
    // Already over the target: one step to the detection reward.
    let over = UavState { target: [3.0, 0.7, 0.15], ..s };
    assert_eq!(m.heuristic_value(&over).unwrap(), Some(300.0));
}

/// To (5, 6) the pillar and the low boxes are in the way: the heuristic flies the geodesic
/// route, longer than the straight line (5.81 m), by its length (not the guide's cost, which
/// counts the crowding near obstacles where there is any).
#[test]
fn heuristic_flies_the_geodesic_round_obstacles() {
    let m = five();
    let s = at([3.0, 0.55, 0.7]);
    let route = m.geodesic().length(s.position) + m.collision_radius();
    assert!(route > 5.81 + 0.3, "{route}");
    let v = m.heuristic_value(&s).unwrap().unwrap();
    assert!((v - flight_value(&m, route)).abs() < 1e-9, "{v} vs {}", flight_value(&m, route));
    assert!(v < flight_value(&m, 5.8064));
    // A target off the prior's mean, over the UAV: the straight line, one step.
    let over = UavState { target: [3.0, 0.7, 0.15], ..s };
    assert_eq!(m.heuristic_value(&over).unwrap(), Some(300.0));
}

#[test]
fn preferred_actions_close_in_without_hitting_anything() {
    let m = five();
    let mut out = vec![];
    m.preferred_actions(&at([3.0, 0.55, 0.7]), &mut out).unwrap();
    // Target (5, 6) lies ahead (+y) and to the right (+x at heading 90°), its route over the
    // low boxes: forward, rolling right and climbing all close in along the guide.
    assert_eq!(out, vec![FORWARD, 3, UP]);
    // Just short of the pillar B (y = 2.0) forward would collide: rolling right (and up) is left.
    m.preferred_actions(&at([3.0, 1.4, 0.7]), &mut out).unwrap();
    assert_eq!(out, vec![3, UP]);
}

/// With more actions than a 64-bit mask holds, the fallback (no action gets closer) still lists
/// exactly the collision-free ones.
#[test]
fn preferred_actions_fall_back_to_the_safe_ones_among_many_actions() {
    // 70 actions: `k` flies backward (−y) when k is even, forward (+y) when it is odd.
    let list: String = (0..70)
        .map(|k| format!("[[actions.list]]\nname = \"a{k}\"\nforward = {}\nlateral = 0.0\nclimb = 0.0\nheading_deg = 90.0\n", if k % 2 == 0 { -0.6 } else { 0.6 }))
        .collect();
    let text = format!("{}\n[actions]\nduration = 1.0\n{list}", builtin("paper-four-obstacles-tags").unwrap());
    let m = UavModel::new(&Scenario::from_toml(&text, "many").unwrap(), 0).unwrap();
    assert_eq!(m.num_actions(), 70);
    // Just short of T1's face (y = 1.9): forward collides, backward is free; the target lies
    // ahead, beyond T1, so no collision-free action gets closer.
    let mut s = at([3.0, 1.15, 0.7]);
    s.target = [3.0, 3.0, 0.15];
    assert_eq!(m.fly(&s, 1, 0.0).1, Event::Collision);
    assert_eq!(m.fly(&s, 0, 0.0).1, Event::None);
    let mut out = vec![];
    m.preferred_actions(&s, &mut out).unwrap();
    assert_eq!(out, (0..70).step_by(2).collect::<Vec<_>>());
}

/// The promise that lets callers skip `legal_actions`: it lists every action wherever the UAV is.
#[test]
fn every_action_is_legal_everywhere() {
    let m = five();
    assert!(m.every_action_legal());
    let mut rng = seeded(4);
    let mut legal = Vec::new();
    for _ in 0..100 {
        let s = m.sample_initial_state(&mut rng).unwrap();
        m.legal_actions(&s, &mut legal).unwrap();
        assert_eq!(legal, (0..m.num_actions()).collect::<Vec<_>>());
    }
}

/// The search tree tries only the flights that clear the obstacles at the estimate.
#[test]
fn the_tree_actions_are_those_clear_of_the_obstacles_at_the_estimate() {
    let m = four();
    let names = |actions: &[usize]| actions.iter().map(|&a| m.action_name(a)).collect::<Vec<_>>();
    let mut actions = Vec::new();
    // 0.15 m short of T1's face (y = 1.9) with the sphere's 0.3 m radius: forward's 0.6 m
    // collides, every other action is clear.
    let mut s = at([3.0, 1.15, 0.7]);
    m.tree_actions(&s, &mut actions).unwrap();
    assert_eq!(names(&actions), ["backward", "roll_left", "roll_right", "up", "down", "hover"]);
    // The same true position, estimated 0.5 m further back: forward is clear at the estimate.
    s.odometry.error = [0.0, -0.5];
    m.tree_actions(&s, &mut actions).unwrap();
    assert_eq!(actions, (0..m.num_actions()).collect::<Vec<_>>());
    // Estimated inside T1, every flight collides at once: the tree keeps them all.
    s.odometry.error = [0.0, 1.0];
    m.tree_actions(&s, &mut actions).unwrap();
    assert_eq!(actions, (0..m.num_actions()).collect::<Vec<_>>());
}

#[test]
fn a_start_that_cannot_be_sampled_names_its_fields() {
    // Validation keeps a scenario from this; a model changed by hand (or a belief sampled
    // around a pose in an obstacle) can still fail, and the message must say what to change.
    let mut sc = scenario("paper-five-obstacles");
    sc.uav.start = [3.0, 2.4, 0.7]; // inside B-pillar, without spread
    sc.uav.start_sd = [0.0; 3];
    let m = UavModel::centred_on(&sc, [5.0, 6.0, 0.15]).unwrap();
    let e = m.sample_initial_state(&mut seeded(1)).unwrap_err().to_string();
    assert!(e.contains("uav.start_sd") && e.contains("planner.safety_margin"), "{e}");
}

/// The preferred rollouts steer as the vehicle can, by the dead reckoning's estimate, and keep
/// clear of the obstacles by the error it may have: an action only the true position shows safe
/// is not preferred, and a gap closes to them as the time since a fix grows.
#[test]
fn preferred_actions_steer_by_the_estimate_clear_of_its_error() {
    let mut sc = scenario("paper-four-obstacles-tags");
    sc.sensors.velocity_bias_sd = 0.02;
    let m = UavModel::new(&sc, 0).unwrap();
    // Before the gap between T2 (x ≤ 2.0) and T3 (x ≥ 3.4), on its centre line, facing +y: the
    // target (2.65, −2.33) lies behind, and backward enters the gap. Just after a fix the
    // clearance is 1.5 sds (the default) of the tag's 0.03 m.
    let mut s = at([2.7, -0.3, 0.7]);
    s.target = [2.65, -2.33, 0.15];
    let mut out = vec![];
    m.preferred_actions(&s, &mut out).unwrap();
    assert!(out.contains(&BACKWARD), "{out:?}");
    // The estimate 0.5 m to the left (x = 2.2): backward from there grazes T2 (x ≤ 2.0 + 0.345 m).
    let astray = UavState { odometry: Odometry { error: [-0.5, 0.0], ..s.odometry }, ..s };
    m.preferred_actions(&astray, &mut out).unwrap();
    assert!(!out.contains(&BACKWARD), "{out:?}");
    // 20 s after a fix at 0.02 m/s the clearance is 1.5 · √(0.03² + 0.4² + 0.05² · 20 / 100) = 0.60 m:
    // the 1.4 m gap is closed.
    let late = UavState { odometry: Odometry { since_fix: 20.0, ..s.odometry }, ..s };
    m.preferred_actions(&late, &mut out).unwrap();
    assert!(!out.contains(&BACKWARD), "{out:?}");
    // Just after a fix made 10 m away the heading bias has turned those 10 m: at 2° the
    // clearance is 1.5 · √(0.03² + (0.0349 · 10)²) = 0.53 m and the gap is closed, at 0.5° (the
    // default) 1.5 · √(0.03² + (0.0087 · 10)²) = 0.14 m and it is open.
    let far = UavState { odometry: Odometry { fixed_at: [2.7, 9.7], ..s.odometry }, ..s };
    m.preferred_actions(&far, &mut out).unwrap();
    assert!(out.contains(&BACKWARD), "{out:?}");
    sc.sensors.heading_bias_sd_deg = 2.0;
    UavModel::new(&sc, 0).unwrap().preferred_actions(&far, &mut out).unwrap();
    assert!(!out.contains(&BACKWARD), "{out:?}");
    // In the gap 200 s after a fix, the clearance (6 m) keeps every flight off the obstacles:
    // the rollout then draws from the tree's actions, clear by the collision radius (the
    // side-steps hit T2 and T3).
    let lost = UavState { position: [2.7, -1.2, 0.7], odometry: Odometry { since_fix: 200.0, ..s.odometry }, ..s };
    m.preferred_actions(&lost, &mut out).unwrap();
    let mut tree = vec![];
    m.tree_actions(&lost, &mut tree).unwrap();
    assert!(out == tree && tree == [FORWARD, BACKWARD, UP, DOWN, HOVER], "{out:?} {tree:?}");
    // The paper's model has no error in the state and keeps no clearance.
    let paper = paper_model("paper-four-obstacles-tags", 0);
    paper.preferred_actions(&late, &mut out).unwrap();
    assert!(out.contains(&BACKWARD), "{out:?}");
}

/// A belief restarted around the estimate of a vehicle with its own navigation is the fix's
/// spread about it (0.05 m here), not the dead reckoning's `observation.odometry_sd`.
#[test]
fn a_restarted_belief_with_position_fixes_has_the_fixes_spread() {
    let mut sc = Scenario::from_toml(builtin("paper-five-obstacles").unwrap(), "five").unwrap();
    sc.sensors.position_sd = Some(0.05);
    let model = UavModel::new(&sc, 0).unwrap();
    let mut rng = seeded(4);
    let estimate = UavState { position: [3.0, 0.55, 0.7], heading: 90f64.to_radians(), ..model.sample_initial_state(&mut rng).unwrap() };
    let belief = model.belief_around(&estimate, &[], 4000, &mut rng).unwrap();
    for axis in 0..2 {
        let values: Vec<f64> = belief.particles().iter().map(|s| s.position[axis]).collect();
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt();
        assert!((mean - estimate.position[axis]).abs() < 0.005 && (sd / 0.05 - 1.0).abs() < 0.05, "axis {axis}: {mean} ± {sd}");
        assert!(belief.particles().iter().all(|s| (s.position[axis] + s.odometry.error[axis] - estimate.position[axis]).abs() < 1e-9));
    }
    // An estimate inside B-pillar, 0.05 m being too little to leave it: the error names the
    // field that set the spread.
    let inside = UavState { position: [3.0, 2.4, 0.7], ..estimate };
    let e = model.belief_around(&inside, &[], 10, &mut rng).unwrap_err().to_string();
    assert!(e.contains("sensors.position_sd"), "{e}");
}

/// A belief placed by the estimate predicted for an action's end: each particle is the estimate
/// less its own error, moved by `observation.prediction_sd` per axis, whatever cell-wide wander
/// its position had; nothing is placed under the paper's model, with position fixes, or inside
/// an obstacle.
#[test]
fn a_belief_is_placed_by_the_predicted_estimate_less_each_error() {
    let model = five();
    let mut rng = seeded(11);
    let estimate = [3.0, 0.55];
    let errors = |i: usize| [0.002 * i as f64 - 0.1, 0.05 - 0.001 * i as f64];
    let mut offsets = [Vec::new(), Vec::new()];
    for i in 0..4000 {
        let wandered = UavState { odometry: Odometry { error: errors(i % 100), ..Odometry::default() }, ..at([2.8 + 0.1 * (i % 5) as f64, 0.6, 0.7]) };
        let placed = model.placed_at_estimate(&wandered, estimate, Some(&mut rng)).unwrap();
        assert_eq!((placed.position[2], placed.odometry), (0.7, wandered.odometry));
        // At an estimate the dead reckoning reports, not predicts: exactly.
        let reported = model.placed_at_estimate(&wandered, estimate, None).unwrap();
        assert_eq!([reported.position[0], reported.position[1]], [0, 1].map(|i| estimate[i] - wandered.odometry.error[i]));
        for axis in 0..2 {
            offsets[axis].push(placed.position[axis] - (estimate[axis] - wandered.odometry.error[axis]));
        }
    }
    for (axis, o) in offsets.iter().enumerate() {
        let mean = o.iter().sum::<f64>() / o.len() as f64;
        let sd = (o.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / o.len() as f64).sqrt();
        let want = model.scenario().observation.prediction_sd;
        assert!(mean.abs() < 0.003 && (sd / want - 1.0).abs() < 0.05, "axis {axis}: {mean} ± {sd} against {want}");
    }
    let state = at([3.0, 0.6, 0.7]);
    assert!(paper_model("paper-five-obstacles", 3).placed_at_estimate(&state, estimate, Some(&mut rng)).is_none());
    let mut sc = scenario("paper-five-obstacles");
    sc.sensors.position_sd = Some(0.05);
    assert!(UavModel::new(&sc, 3).unwrap().placed_at_estimate(&state, estimate, Some(&mut rng)).is_none());
    // B-pillar's centre: no error the belief holds leaves it.
    assert!(model.placed_at_estimate(&state, [3.0, 2.4], None).is_none());
}
