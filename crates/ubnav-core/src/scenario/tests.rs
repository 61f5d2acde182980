use super::*;

const MINIMAL: &str = r#"
[scenario]
name = "t"
[region]
min = [0.0, 0.0, 0.0]
max = [6.0, 6.0, 2.0]
[[obstacles]]
name = "box"
min = [2.0, 2.0, 0.0]
max = [3.0, 3.0, 1.0]
[uav]
start = [1.0, 1.0, 0.7]
[target]
locations = [[5.0, 5.0, 0.15]]
"#;

fn error_of(text: &str) -> ScenarioError {
    Scenario::from_toml(text, "test.toml").unwrap_err()
}

fn with(extra: &str) -> String {
    format!("{MINIMAL}\n{extra}")
}

#[test]
fn builtin_scenarios_load_with_paper_defaults() {
    for (name, text) in BUILTIN {
        let s = Scenario::from_toml(text, name).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.scenario.name, *name);
        assert_eq!(s.uav.start, [3.0, 0.55, 0.7]);
        assert_eq!(s.actions.list.len(), 7);
        assert_eq!((s.rewards.detection, s.rewards.collision, s.rewards.out_of_region, s.rewards.move_cost), (300.0, -70.0, -70.0, -2.0));
        assert_eq!(s.rewards.discount, 0.97);
        assert_eq!((s.observation.down_camera.alpha_w, s.observation.down_camera.alpha_h), (0.96, 0.56));
        assert_eq!(s.observation.down_camera.alpha_s, 0.2256);
        assert_eq!(s.planner.planning_time, s.actions.duration);
    }
    let five = Scenario::from_toml(builtin("paper-five-obstacles").unwrap(), "five").unwrap();
    assert_eq!(five.obstacles.len(), 5);
    assert!(five.obstacles.iter().any(|o| o.max[2] < 1.0), "some obstacles are low enough to fly over");
    let four = Scenario::from_toml(builtin("paper-four-obstacles-tags").unwrap(), "four").unwrap();
    assert_eq!(four.obstacles.len(), 4);
    assert!(four.obstacles.iter().all(|o| !o.tags.is_empty()));
    assert_eq!(four.target.locations, vec![[2.65, -2.33, 0.15]]);
}

#[test]
fn table_1_actions_are_the_defaults() {
    let s = Scenario::from_toml(MINIMAL, "t").unwrap();
    let table: Vec<(&str, f64, f64, f64, f64)> =
        s.actions.list.iter().map(|a| (a.name.as_str(), a.forward, a.lateral, a.climb, a.heading_deg)).collect();
    assert_eq!(
        table,
        vec![
            ("forward", 0.6, 0.0, 0.0, 90.0),
            ("backward", -0.6, 0.0, 0.0, 90.0),
            ("roll_left", 0.0, 0.6, 0.0, 90.0),
            ("roll_right", 0.0, -0.6, 0.0, 90.0),
            ("up", 0.0, 0.0, 0.3, 90.0),
            ("down", 0.0, 0.0, -0.3, 90.0),
            ("hover", 0.0, 0.0, 0.0, 90.0),
        ]
    );
}

#[test]
fn user_values_override_defaults_and_round_trip() {
    let s = Scenario::from_toml(&with("[rewards]\ndetection = 500.0"), "t").unwrap();
    assert_eq!(s.rewards.detection, 500.0);
    assert_eq!(s.rewards.collision, -70.0, "other keys of the table keep their defaults");
    let again = Scenario::from_toml(&s.to_toml(), "round trip").unwrap();
    assert_eq!(again, s);
}

#[test]
fn missing_field_is_named() {
    let e = error_of("[scenario]\nname = \"t\"\n[region]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n[target]\nlocations = [[0.5, 0.5, 0.1]]");
    assert_eq!(e.field, "uav");
    assert!(e.problem.contains("missing field `start`"), "{e}");
    assert_eq!(e.source_name, "test.toml");
}

#[test]
fn wrong_type_is_named() {
    let e = error_of(&MINIMAL.replace("start = [1.0, 1.0, 0.7]", "start = \"home\""));
    assert_eq!(e.field, "uav.start");
    assert!(e.problem.contains("invalid type"), "{e}");
}

#[test]
fn change_handling_is_a_choice_of_three() {
    let s = Scenario::from_toml(&with("[planner]\non_change = \"reset\""), "t.toml").unwrap();
    assert_eq!(s.planner.on_change, OnChange::Reset);
    let s = Scenario::from_toml(&with("[planner]\non_change = \"auto\""), "t.toml").unwrap();
    assert_eq!(s.planner.on_change, OnChange::Auto);
    assert_eq!(Scenario::from_toml(&with("[planner]\non_change = \"revise\""), "t.toml").unwrap().planner.on_change, OnChange::Revise);
    assert_eq!(Scenario::from_toml(MINIMAL, "t.toml").unwrap().planner.on_change, OnChange::Auto);
    let e = error_of(&with("[planner]\non_change = \"forget\""));
    assert_eq!(e.field, "planner.on_change");
    assert!(e.problem.contains("revise") && e.problem.contains("reset") && e.problem.contains("auto"), "{e}");
}

#[test]
fn nan_is_rejected() {
    let e = error_of(&with("[rewards]\nmove = nan"));
    assert_eq!(e.field, "rewards.move");
    assert!(e.problem.contains("finite"), "{e}");
}

#[test]
fn negative_size_is_rejected() {
    let e = error_of(&MINIMAL.replace("max = [3.0, 3.0, 1.0]", "max = [1.5, 3.0, 1.0]"));
    assert_eq!(e.field, "obstacles[0].max");
    assert!(e.problem.contains("negative or zero size along x"), "{e}");
}

#[test]
fn obstacle_outside_region_is_rejected() {
    let e = error_of(&MINIMAL.replace("max = [3.0, 3.0, 1.0]", "max = [3.0, 7.0, 1.0]"));
    assert_eq!(e.field, "obstacles[0]");
    assert!(e.problem.contains("not inside the flying region"), "{e}");
}

#[test]
fn start_inside_obstacle_is_rejected() {
    let e = error_of(&MINIMAL.replace("start = [1.0, 1.0, 0.7]", "start = [2.5, 2.5, 0.7]"));
    assert_eq!(e.field, "uav.start");
    assert!(e.problem.contains("inside obstacle `box`"), "{e}");
    // Within the collision radius counts as inside.
    let e = error_of(&MINIMAL.replace("start = [1.0, 1.0, 0.7]", "start = [1.9, 2.5, 0.7]"));
    assert_eq!(e.field, "uav.start");
}

#[test]
fn unknown_key_is_rejected() {
    let e = error_of(&MINIMAL.replace("collision_radius", "colision_radius").replace("[uav]", "[uav]\ncolision_radius = 0.2"));
    assert_eq!(e.field, "uav.colision_radius");
    assert!(e.problem.contains("unknown field `colision_radius`"), "{e}");
    let e = error_of(&with("[wind]\nspeed = 3.0"));
    assert!(e.problem.contains("unknown field `wind`"), "{e}");
}

#[test]
fn syntax_error_reports_line() {
    let e = error_of("[scenario\nname = 1");
    assert_eq!(e.field, "(syntax)");
    assert!(e.problem.contains("line 1"), "{e}");
}

#[test]
fn step_response_tables_must_fit_the_action() {
    let e = error_of(&with("[step_response]\nvelocity = [0.0, 1.0]"));
    assert_eq!(e.field, "step_response.velocity");
    assert!(e.problem.contains("must have 11 values"), "{e}");
    let e = error_of(&with("[step_response]\ndt = 0.3"));
    assert_eq!(e.field, "step_response.dt");
    let e = error_of(&with("[step_response]\naltitude = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.9]"));
    assert_eq!(e.field, "step_response.altitude[10]");
}

#[test]
fn tag_must_lie_on_its_face() {
    let e = error_of(&MINIMAL.replace("max = [3.0, 3.0, 1.0]", "max = [3.0, 3.0, 1.0]\ntags = [{ id = 1, face = \"-y\", center = [2.5, 2.1, 0.5] }]"));
    assert_eq!(e.field, "obstacles[0].tags[0].center");
    let e = error_of(&MINIMAL.replace("max = [3.0, 3.0, 1.0]", "max = [3.0, 3.0, 1.0]\ntags = [{ id = 1, face = \"up\" }]"));
    assert_eq!(e.field, "obstacles[0].tags[0].face");
}

#[test]
fn other_ranges() {
    assert_eq!(error_of(&with("[rewards]\ndiscount = 1.5")).field, "rewards.discount");
    assert_eq!(error_of(&MINIMAL.replace("[uav]", "[uav]\ncollision_radius = -0.1")).field, "uav.collision_radius");
    assert_eq!(error_of(&with("[observation]\ncell_size = [0.3, 0.0, 0.3]")).field, "observation.cell_size[y]");
    assert_eq!(error_of(&MINIMAL.replace("[[5.0, 5.0, 0.15]]", "[]")).field, "target.locations");
    assert_eq!(error_of(&MINIMAL.replace("[[5.0, 5.0, 0.15]]", "[[9.0, 5.0, 0.15]]")).field, "target.locations[0]");
}

#[test]
fn changes_parse_and_apply_in_time_order() {
    let s = Scenario::from_toml(
        &with(
            r#"
[[changes]]
time = 5.0
kind = "remove_obstacle"
name = "wall"
[[changes]]
time = 2.0
kind = "add_obstacle"
name = "wall"
min = [4.0, 1.0, 0.0]
max = [4.5, 2.0, 2.0]
tags = [{ id = 7, face = "-y" }]
[[changes]]
time = 3.0
kind = "move_obstacle"
name = "box"
min = [2.0, 3.0, 0.0]
max = [3.0, 4.0, 1.0]
[[changes]]
time = 3.5
kind = "set_tags"
obstacle = "box"
tags = []
[[changes]]
time = 6.0
kind = "target_prior"
mean = [5.0, 1.0, 0.15]
"#,
        ),
        "t",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.changes.len(), 5);
    assert_eq!(s.changes[0].time, 5.0);
    assert_eq!(s.changes[0].change, Change::RemoveObstacle { name: "wall".into() });
    assert!(matches!(&s.changes[1].change, Change::AddObstacle { name, tags, .. } if name == "wall" && tags.len() == 1));
    assert_eq!(s.changes[4].change, Change::TargetPrior { mean: [5.0, 1.0, 0.15], sd: None });
    // The changes survive a round trip through TOML.
    let again = Scenario::from_toml(&s.to_toml(), "again").unwrap();
    assert_eq!(again.changes, s.changes);
    // No changes: nothing in the output either.
    assert!(!Scenario::from_toml(MINIMAL, "t").unwrap().to_toml().contains("changes"));
}

#[test]
fn change_errors_name_the_change_and_key() {
    let e = error_of(&with("[[changes]]\ntime = 1.0\nkind = \"remove_obstacle\"\nname = \"nope\""));
    assert_eq!((e.field.as_str(), e.problem.contains("no obstacle `nope`")), ("changes[0].name", true), "{e}");
    let e = error_of(&with("[[changes]]\ntime = -1.0\nkind = \"remove_obstacle\"\nname = \"box\""));
    assert_eq!(e.field, "changes[0].time", "{e}");
    // Removing before adding, in time order, fails even if the file lists the add first.
    let e = error_of(&with(
        "[[changes]]\ntime = 2.0\nkind = \"add_obstacle\"\nname = \"w\"\nmin = [4.0, 1.0, 0.0]\nmax = [4.5, 2.0, 2.0]\n[[changes]]\ntime = 1.0\nkind = \"remove_obstacle\"\nname = \"w\"",
    ));
    assert_eq!(e.field, "changes[1].name", "{e}");
    let e = error_of(&with("[[changes]]\ntime = 1.0\nkind = \"add_obstacle\"\nname = \"out\"\nmin = [5.0, 5.0, 0.0]\nmax = [7.0, 6.0, 1.0]"));
    assert!(e.field.starts_with("changes[0]") && e.problem.contains("not inside the flying region"), "{e}");
    let e = error_of(&with("[[changes]]\ntime = 1.0\nkind = \"explode\""));
    assert!(e.field.starts_with("changes"), "{e}");
    let e = error_of(&with("[[changes]]\ntime = 1.0\nkind = \"remove_obstacle\"\nname = \"box\"\ncolour = \"red\""));
    assert!(e.problem.contains("colour"), "{e}");
    let e = error_of(&with("[[changes]]\ntime = 1.0\nkind = \"target_prior\"\nmean = [9.0, 1.0, 0.1]"));
    assert_eq!(e.field, "changes[0].mean", "{e}");
}

#[test]
fn failsafe_and_mavlink_sections_are_validated() {
    let sc = Scenario::from_toml(MINIMAL, "test.toml").unwrap();
    assert_eq!(sc.mavlink.command, CommandPath::Velocity);
    assert_eq!(sc.mavlink.origin(&sc.uav), [sc.uav.start[0], sc.uav.start[1], 0.0], "under the start by default");
    let e = error_of(&with("[mavlink]\nsetpoint_rate = 10.0"));
    assert_eq!(e.field, "mavlink.setpoint_rate");
    assert!(e.problem.contains("at least 20 Hz"), "{e}");
    let e = error_of(&with("[mavlink]\ncommand = \"position\""));
    assert_eq!(e.field, "mavlink.command");
    let e = error_of(&with("[mavlink]\nhover_thrust = 1.5"));
    assert_eq!(e.field, "mavlink.hover_thrust");
    let e = error_of(&with("[failsafe]\nlink_hold_after = 2.0\nlink_land_after = 1.5"));
    assert_eq!(e.field, "failsafe.link_land_after");
    assert!(e.problem.contains("longer than failsafe.link_hold_after"), "{e}");
    let e = error_of(&with("[failsafe]\ngeofence_margin = -0.1"));
    assert_eq!(e.field, "failsafe.geofence_margin");
    let sc = Scenario::from_toml(&with("[mavlink]\ncommand = \"rates\"\norigin = [1.0, 2.0, 0.0]"), "test.toml").unwrap();
    assert_eq!((sc.mavlink.command, sc.mavlink.origin(&sc.uav)), (CommandPath::Rates, [1.0, 2.0, 0.0]));
}

#[test]
fn a_telemetry_timeout_must_end_before_the_link_hold() {
    for value in ["2.0", "0.01"] {
        let e = error_of(&with(&format!("[mavlink]\ntelemetry_timeout = {value}")));
        assert_eq!(e.field, "mavlink.telemetry_timeout");
        assert!(e.problem.contains("shorter than failsafe.link_hold_after (2 s)"), "{e}");
    }
}

#[test]
fn a_negative_drag_feed_forward_is_refused() {
    let e = error_of(&with("[mavlink]\ndrag_feedforward = -1.0"));
    assert_eq!(e.field, "mavlink.drag_feedforward");
    assert!(e.problem.contains("[0, 10]"), "{e}");
    let e = error_of(&with("[mavlink]\ncommand = \"rates\"\ndrag_feedforward = 1.0"));
    assert!(e.field == "mavlink.drag_feedforward" && e.problem.contains("velocity\" only"), "{e}");
}

#[test]
fn times_a_duration_cannot_hold_are_rejected_by_name() {
    // 1e300 s must be refused before it reaches Duration::from_secs_f64, which panics on it.
    for (table, key) in [
        ("planner", "planning_time"),
        ("runtime", "time_limit"),
        ("failsafe", "link_hold_after"),
        ("mavlink", "heartbeat_timeout"),
        ("mavlink", "command_timeout"),
        ("mavlink", "stream_before_mode"),
        ("mavlink", "telemetry_timeout"),
        ("mavlink", "takeoff_timeout"),
        ("vehicle", "hover_time"),
    ] {
        let e = error_of(&with(&format!("[{table}]\n{key} = 1e300")));
        assert_eq!(e.field, format!("{table}.{key}"));
        assert!(e.problem.contains("at most 86400"), "{e}");
    }
    let e = error_of(&with("[failsafe]\nlink_hold_after = 1.0\nlink_land_after = 1e300"));
    assert_eq!(e.field, "failsafe.link_land_after");
    let s = Scenario::from_toml(&with("[planner]\nplanning_time = 86400.0"), "t.toml").unwrap();
    assert_eq!(s.planner.planning_time, crate::seconds::MAX_SECONDS, "a day is allowed");
}

#[test]
fn an_action_duration_beyond_a_day_is_rejected() {
    // With one tick per action (rate = 1 / duration) the runtime's pacing would convert it.
    let e = error_of(&with("[actions]\nduration = 1e300\n[step_response]\ndt = 1e300\nvelocity = [0.0, 1.0]\nheading = [0.0, 1.0]\naltitude = [0.0, 1.0]"));
    assert_eq!(e.field, "actions.duration");
    assert!(e.problem.contains("at most 86400"), "{e}");
}

#[test]
fn particle_counts_have_a_maximum() {
    // 100 000 000 particles aborted the process on the allocation.
    let e = error_of(&with("[planner]\nparticles = 100000000"));
    assert_eq!(e.field, "planner.particles");
    assert!(e.problem.contains("at most 1000000"), "{e}");
    assert_eq!(error_of(&with("[planner]\nparticles = 0")).field, "planner.particles");
    assert!(Scenario::from_toml(&with("[planner]\nparticles = 1000000"), "t.toml").is_ok());
    // The recorded ones too; none is a choice.
    let e = error_of(&with("[runtime]\nrecord_particles = 100000000"));
    assert_eq!(e.field, "runtime.record_particles");
    assert!(e.problem.contains("at most 1000000"), "{e}");
    assert!(Scenario::from_toml(&with("[runtime]\nrecord_particles = 0"), "t.toml").is_ok());
}

#[test]
fn a_position_fix_needs_a_positive_accuracy() {
    // The default geofence margin is 0.5 m: at most 0.1667 m.
    for value in ["0.0", "-0.3", "nan", "0.17"] {
        let e = error_of(&with(&format!("[sensors]\nposition_sd = {value}")));
        assert_eq!(e.field, "sensors.position_sd", "{value}");
        assert!(e.problem.contains("a third of failsafe.geofence_margin (0.5 m)") || e.problem.contains("finite"), "{e}");
    }
    let e = error_of(&with("[sensors]\nposition_sd = 0.1\n[planner]\nodometry_model = \"independent\""));
    assert!(e.field == "sensors.position_sd" && e.problem.contains("odometry_model = \"drift\""), "{e}");
    let sc = Scenario::from_toml(&with("[sensors]\nposition_sd = 0.15"), "t.toml").unwrap();
    let default = Scenario::from_toml(&with(""), "t.toml").unwrap();
    assert_eq!((sc.sensors.position_sd, default.sensors.position_sd), (Some(0.15), None));
    for value in ["-1.0", "inf"] {
        let e = error_of(&with(&format!("[sensors]\nposition_sd = 0.1\nposition_correlation_time = {value}")));
        assert_eq!(e.field, "sensors.position_correlation_time", "{value}");
    }
    assert_eq!(default.sensors.position_correlation_time, 10.0);
}

#[test]
fn a_gps_origin_is_a_place_on_earth() {
    let e = error_of(&with("[mavlink]\ngps_origin = [95.0, 10.0, 500.0]"));
    assert_eq!(e.field, "mavlink.gps_origin");
    assert!(e.problem.contains("latitude -90..90"), "{e}");
    assert!(Scenario::from_toml(&with("[mavlink]\ngps_origin = [-35.36, 149.17, 584.0]"), "t.toml").is_ok());
}

#[test]
fn the_planning_margin_fits_in_an_action() {
    let e = error_of(&with("[runtime]\nplanning_margin = 1.0"));
    assert_eq!(e.field, "runtime.planning_margin");
    assert!(e.problem.contains("shorter than actions.duration (1 s)"), "{e}");
    assert_eq!(error_of(&with("[runtime]\nplanning_margin = -0.1")).field, "runtime.planning_margin");
    assert!(Scenario::from_toml(&with("[runtime]\nplanning_margin = 0.0"), "t.toml").is_ok());
    assert_eq!(error_of(&with("[runtime]\noverrun_window = 0")).field, "runtime.overrun_window");
}

#[test]
fn changes_must_leave_the_start_and_the_target_possible() {
    // These loaded, and the mission began inside an obstacle or searched for a covered target.
    let add = |time: f64, min: &str, max: &str| with(&format!("[[changes]]\ntime = {time}\nkind = \"add_obstacle\"\nname = \"new\"\nmin = {min}\nmax = {max}"));
    let e = error_of(&add(0.0, "[0.5, 0.5, 0.0]", "[1.5, 1.5, 1.0]"));
    assert_eq!(e.field, "changes[0]");
    assert!(e.problem.contains("obstacle `new` covers uav.start"), "{e}");
    assert!(Scenario::from_toml(&add(3.0, "[0.5, 0.5, 0.0]", "[1.5, 1.5, 1.0]"), "t.toml").is_ok(), "later, the UAV has left the start");
    let e = error_of(&add(3.0, "[4.5, 4.5, 0.0]", "[5.5, 5.5, 1.0]"));
    assert_eq!(e.field, "changes[0]");
    assert!(e.problem.contains("leaves target.locations[0] [5.0, 5.0, 0.15] is inside obstacle `new`"), "{e}");
    let e = error_of(&with("[[changes]]\ntime = 1.0\nkind = \"move_obstacle\"\nname = \"box\"\nmin = [4.5, 4.5, 0.0]\nmax = [5.5, 5.5, 1.0]"));
    assert!(e.field == "changes[0]" && e.problem.contains("target.locations[0]"), "{e}");
    let prior = |sd: &str| with(&format!("[[changes]]\ntime = 1.0\nkind = \"target_prior\"\nmean = [2.5, 2.5, 0.5]\nsd = {sd}"));
    let e = error_of(&prior("[0.0, 0.0, 0.0]"));
    assert_eq!(e.field, "changes[0].mean");
    assert!(e.problem.contains("without spread") && e.problem.contains("obstacle `box`"), "{e}");
    assert!(Scenario::from_toml(&prior("[1.0, 1.0, 0.0]"), "t.toml").is_ok(), "with spread, some of the prior lies outside");
    // An obstacle added later over a prior without spread.
    let e = error_of(&with(
        "[[changes]]\ntime = 1.0\nkind = \"target_prior\"\nmean = [4.0, 1.0, 0.15]\nsd = [0.0, 0.0, 0.0]\n[[changes]]\ntime = 2.0\nkind = \"add_obstacle\"\nname = \"lid\"\nmin = [3.5, 0.5, 0.0]\nmax = [4.5, 1.5, 1.0]",
    ));
    assert_eq!(e.field, "changes[1]");
    assert!(e.problem.contains("without spread"), "{e}");
}

const START: &str = "start = [1.0, 1.0, 0.7]";
const TARGET: &str = "locations = [[5.0, 5.0, 0.15]]";

/// MINIMAL with the line `line` of its `[uav]` or `[target]` table replaced by `keys`.
fn uav_and(line: &str, keys: &str) -> String {
    assert!(MINIMAL.contains(line));
    MINIMAL.replace(line, keys)
}

#[test]
fn spreads_are_at_most_the_regions_size() {
    // 1e9 m passed once and failed only when the run drew 1000 targets outside the region.
    let e = error_of(&uav_and(TARGET, "locations = [[5.0, 5.0, 0.15]]\nsd = [1e9, 1e9, 0.0]"));
    assert_eq!(e.field, "target.sd[x]");
    assert!(e.problem.contains("at most the region's size along x (6 m)"), "{}", e.problem);
    let e = error_of(&uav_and(START, "start = [1.0, 1.0, 0.7]\nstart_sd = [0.1, 0.1, 2.5]"));
    assert_eq!(e.field, "uav.start_sd[z]");
    // The region's size itself is still accepted, and so is a prior's in a change.
    Scenario::from_toml(&uav_and(START, "start = [1.0, 1.0, 0.7]\nstart_sd = [6.0, 6.0, 2.0]"), "t").unwrap();
    let e = error_of(&with("[[changes]]\ntime = 1.0\nkind = \"target_prior\"\nmean = [5.0, 5.0, 0.15]\nsd = [1e6, 0.0, 0.0]"));
    assert_eq!(e.field, "changes[0].sd[x]");
}

#[test]
fn the_safety_margin_must_leave_the_planners_start_free() {
    let five = builtin("paper-five-obstacles").unwrap();
    let e = error_of(&format!("{five}\n[planner]\nsafety_margin = 50.0"));
    assert_eq!(e.field, "planner.safety_margin");
    assert!(e.problem.contains("into obstacle"), "{}", e.problem);
    // MINIMAL's start is 1.41 m from its box: 0.3 + 1.0 clears it, 0.3 + 1.2 does not.
    Scenario::from_toml(&with("[planner]\nsafety_margin = 1.0"), "t").unwrap();
    assert_eq!(error_of(&with("[planner]\nsafety_margin = 1.2")).field, "planner.safety_margin");
}

#[test]
fn the_start_sphere_lies_inside_the_region() {
    let start = |p: &str| uav_and(START, &format!("start = {p}"));
    let e = error_of(&start("[0.0, 0.0, 0.0]"));
    assert_eq!(e.field, "uav.start");
    assert!(e.problem.contains("within the collision radius 0.3 m of the flying region's faces"), "{}", e.problem);
    assert_eq!(error_of(&start("[1.0, 1.0, 1.8]")).field, "uav.start", "near the ceiling");
    Scenario::from_toml(&start("[0.3, 0.3, 0.3]"), "t").unwrap();
}

#[test]
fn a_target_at_the_regions_top_is_refused() {
    let e = error_of(&uav_and(TARGET, "locations = [[5.0, 5.0, 2.0]]"));
    assert_eq!(e.field, "target.locations[0]");
    assert!(e.problem.contains("can never see it"), "{}", e.problem);
    let prior = |sd: &str| with(&format!("[[changes]]\ntime = 1.0\nkind = \"target_prior\"\nmean = [5.0, 5.0, 2.0]\nsd = {sd}"));
    assert_eq!(error_of(&prior("[0.1, 0.1, 0.0]")).field, "changes[0].mean");
    Scenario::from_toml(&prior("[0.1, 0.1, 0.5]"), "t").unwrap();
}

#[test]
fn rates_have_a_maximum() {
    // 1e9 Hz passed and a run at it never ended.
    for (table, key) in [("runtime", "rate"), ("control", "rate"), ("mavlink", "setpoint_rate")] {
        let e = error_of(&with(&format!("[{table}]\n{key} = 1e9")));
        assert_eq!(e.field, format!("{table}.{key}"));
        assert!(e.problem.contains("at most 1000 Hz"), "{}", e.problem);
        Scenario::from_toml(&with(&format!("[{table}]\n{key} = 1000.0")), "t").unwrap();
    }
}

#[test]
fn angles_and_action_references_have_limits() {
    for (extra, field) in [
        (uav_and(START, "start = [1.0, 1.0, 0.7]\nheading_deg = 720.0"), "uav.heading_deg"),
        (uav_and(START, "start = [1.0, 1.0, 0.7]\nheading_deg = -1e300"), "uav.heading_deg"),
        (uav_and(START, "start = [1.0, 1.0, 0.7]\nheading_sd_deg = 1e6"), "uav.heading_sd_deg"),
        (with("[sensors]\nheading_bias_sd_deg = 181.0"), "sensors.heading_bias_sd_deg"),
        (with("[motion]\nheading_deviation_sd_deg = 1e6"), "motion.heading_deviation_sd_deg"),
    ] {
        assert_eq!(error_of(&extra).field, field, "{extra}");
    }
    Scenario::from_toml(&uav_and(START, "start = [1.0, 1.0, 0.7]\nheading_deg = -360.0\nheading_sd_deg = 180.0"), "t").unwrap();
    let action = |keys: &str| with(&format!("[[actions.list]]\nname = \"a\"\nforward = 0.0\nlateral = 0.0\nclimb = 0.0\nheading_deg = 90.0\n{keys}"));
    for (key, value, field) in [("forward", "1e6", "forward"), ("lateral", "-31.0", "lateral"), ("climb", "2.5", "climb"), ("heading_deg", "400.0", "heading_deg")] {
        let text = action("").replace(&format!("{key} = {}", if key == "heading_deg" { "90.0" } else { "0.0" }), &format!("{key} = {value}"));
        let e = error_of(&text);
        assert_eq!(e.field, format!("actions.list[0].{field}"), "{text}");
    }
    Scenario::from_toml(&action("").replace("forward = 0.0", "forward = 30.0"), "t").unwrap();
}

#[test]
fn blank_obstacle_names_are_refused_like_other_names() {
    let e = error_of(&with("[[obstacles]]\nname = \" \"\nmin = [4.0, 1.0, 0.0]\nmax = [5.0, 2.0, 1.0]"));
    assert_eq!((e.field.as_str(), e.problem.as_str()), ("obstacles[1].name", "must not be empty or blank"));
    let e = error_of(&with("[[changes]]\ntime = 1.0\nkind = \"add_obstacle\"\nname = \"\"\nmin = [4.0, 1.0, 0.0]\nmax = [5.0, 2.0, 1.0]"));
    assert_eq!(e.field, "changes[0].name");
}

#[test]
fn perception_keys_are_validated() {
    let sc = Scenario::from_toml(MINIMAL, "test.toml").unwrap();
    assert_eq!((sc.perception.dictionary.as_str(), sc.sensors.camera), ("DICT_4X4_50", CameraMode::Synthetic));
    assert_eq!(dictionary_size("DICT_4X4_50"), Ok(50));
    let tagged = MINIMAL.replace("max = [3.0, 3.0, 1.0]", "max = [3.0, 3.0, 1.0]\ntags = [{ id = 60, face = \"-y\" }]");
    let e = error_of(&tagged);
    assert_eq!(e.field, "obstacles[0].tags[0].id");
    assert!(e.problem.contains("DICT_4X4_50 holds markers 0 to 49, not id 60"), "{e}");
    Scenario::from_toml(&tagged.replace("face = \"-y\"", "face = \"-y\", dictionary = \"DICT_4X4_100\""), "test.toml").unwrap();
    let e = error_of(&tagged.replace("id = 60", "id = 0"));
    assert_eq!(e.field, "perception.target.marker_id", "the target marker may not be a tag");
    for (extra, field) in [
        ("[perception]\ndictionary = \"DICT_4X4_51\"", "perception.dictionary"),
        ("[perception]\ntag_size = -0.2", "perception.tag_size"),
        ("[perception.front_camera]\nresolution = [640, 20000]", "perception.front_camera.resolution[1]"),
        ("[perception.down_camera]\nrate = 5000.0", "perception.down_camera.rate"),
        ("[perception.target]\ncolour = [300, 0, 0]", "perception.target.colour[0]"),
        ("[perception.render]\nblur_sd = -1.0", "perception.render.blur_sd"),
        ("[sensors]\ncamera = \"painted\"", "sensors.camera"),
        ("[perception]\nfix_heading_sd_deg = 0.0", "perception.fix_heading_sd_deg"),
    ] {
        assert_eq!(error_of(&with(extra)).field, field, "{extra}");
    }
}

#[test]
fn an_undiscounted_search_needs_a_maximum_depth() {
    let e = error_of(&with("[rewards]\ndiscount = 1.0"));
    assert_eq!(e.field, "planner.max_depth");
    assert!(e.problem.contains("rewards.discount is 1"), "{e}");
    for bad in ["0", "100001"] {
        let e = error_of(&with(&format!("[planner]\nmax_depth = {bad}")));
        assert_eq!(e.field, "planner.max_depth");
        assert!(e.problem.contains(bad), "{e}");
    }
    let s = Scenario::from_toml(&with("[rewards]\ndiscount = 1.0\n[planner]\nmax_depth = 40"), "t.toml").unwrap();
    assert_eq!(s.planner.max_depth, Some(40));
    let settings = crate::runtime::planner_settings(&s, crate::solvers::Budget::simulations(10), 1, 0);
    assert_eq!(settings.max_depth, Some(40));
    assert_eq!(Scenario::from_toml(MINIMAL, "t.toml").unwrap().planner.max_depth, None);
}

#[test]
fn calibration_paths_are_taken_from_the_scenario_files_directory() {
    // The scenario in <tmp>/flight/room.toml names cal/front.yaml: <tmp>/flight/cal/front.yaml,
    // wherever the working directory is; the down camera's absolute path stays as it is.
    let root = std::env::temp_dir().join(format!("ubnav-calibration-paths-{}", std::process::id()));
    let cal = root.join("flight").join("cal");
    std::fs::create_dir_all(&cal).unwrap();
    std::fs::write(cal.join("front.yaml"), "%YAML:1.0\n").unwrap();
    let down = root.join("down.yaml");
    std::fs::write(&down, "%YAML:1.0\n").unwrap();
    let file = root.join("flight").join("room.toml");
    let text = with(&format!("[perception.front_camera]\ncalibration = \"cal/front.yaml\"\n[perception.down_camera]\ncalibration = \"{}\"", down.display()));
    std::fs::write(&file, &text).unwrap();
    let sc = Scenario::load(&file).unwrap();
    assert_eq!(std::path::PathBuf::from(&sc.perception.front_camera.calibration), cal.join("front.yaml"));
    assert_eq!(std::path::PathBuf::from(&sc.perception.down_camera.calibration), down);
    // The scenario's TOML names the resolved file, so that it loads again from anywhere.
    assert_eq!(Scenario::from_toml(&sc.to_toml(), "again").unwrap().perception.front_camera, sc.perception.front_camera);
    // A missing file is an error naming the scenario file and the field.
    std::fs::remove_file(cal.join("front.yaml")).unwrap();
    let e = Scenario::load(&file).unwrap_err();
    assert_eq!((e.source_name.as_str(), e.field.as_str()), (file.display().to_string().as_str(), "perception.front_camera.calibration"));
    assert!(e.problem.contains(&format!("no such file `{}`", cal.join("front.yaml").display())), "{e}");
    std::fs::remove_dir_all(&root).unwrap();
}
