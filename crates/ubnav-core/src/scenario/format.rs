//! The scenario file's schema. Field names are the file's keys; docs/scenarios.md documents
//! each with its unit and default.

use serde::{Deserialize, Serialize};

use crate::geometry::{Aabb, Vec3};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub scenario: Meta,
    pub region: Aabb,
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    pub uav: Uav,
    pub target: Target,
    pub actions: Actions,
    pub motion: Motion,
    pub step_response: StepResponse,
    pub observation: Observation,
    pub rewards: Rewards,
    pub terminal: Terminal,
    pub planner: Planner,
    pub vehicle: Vehicle,
    pub sensors: Sensors,
    pub control: Control,
    pub runtime: Runtime,
    pub failsafe: Failsafe,
    pub mavlink: Mavlink,
    pub perception: super::perception::Perception,
    /// Changes of the environment during the mission, each at its time (none by default).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub changes: Vec<ScheduledChange>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    pub name: String,
    pub description: String,
    /// What was reconstructed and why, or any other remark.
    pub notes: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    pub name: String,
    pub min: Vec3,
    pub max: Vec3,
    #[serde(default)]
    pub tags: Vec<Tag>,
}

impl Obstacle {
    pub fn aabb(&self) -> Aabb {
        Aabb::new(self.min, self.max)
    }
}

/// A vertical face of a box, named by its outward normal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Face {
    #[serde(rename = "+x")]
    PosX,
    #[serde(rename = "-x")]
    NegX,
    #[serde(rename = "+y")]
    PosY,
    #[serde(rename = "-y")]
    NegY,
}

impl Face {
    pub fn normal(self) -> Vec3 {
        match self {
            Face::PosX => [1.0, 0.0, 0.0],
            Face::NegX => [-1.0, 0.0, 0.0],
            Face::PosY => [0.0, 1.0, 0.0],
            Face::NegY => [0.0, -1.0, 0.0],
        }
    }

    /// The face's name in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            Face::PosX => "+x",
            Face::NegX => "-x",
            Face::PosY => "+y",
            Face::NegY => "-y",
        }
    }

    /// The axis the face is perpendicular to and whether it is the box's max side on it.
    pub fn axis(self) -> (usize, bool) {
        match self {
            Face::PosX => (0, true),
            Face::NegX => (0, false),
            Face::PosY => (1, true),
            Face::NegY => (1, false),
        }
    }
}

/// An AR tag printed on an obstacle face.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tag {
    pub id: u32,
    pub face: Face,
    /// The tag's centre, on the face; the face's centre when omitted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<Vec3>,
    /// Side length of the black square (m); `perception.tag_size` when omitted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<f64>,
    /// ArUco dictionary; `perception.dictionary` when omitted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dictionary: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Uav {
    /// The take-off point the initial belief is centred on (m).
    pub start: Vec3,
    /// Standard deviation of the initial position, per axis (m), Eq. (1).
    pub start_sd: Vec3,
    pub heading_deg: f64,
    pub heading_sd_deg: f64,
    /// Radius of the sphere that must stay clear of obstacles (m).
    pub collision_radius: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// The believed target positions (means of the target prior) this scenario is flown with.
    pub locations: Vec<Vec3>,
    /// Standard deviation of the target prior, per axis (m).
    pub sd: Vec3,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Actions {
    /// Action duration T_a (s).
    pub duration: f64,
    pub list: Vec<ActionSpec>,
}

/// One motion command: the references of the four controllers (Table 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionSpec {
    pub name: String,
    /// Forward velocity reference V_f* (m/s, body frame).
    pub forward: f64,
    /// Lateral velocity reference V_l* (m/s, body frame, positive to the left).
    pub lateral: f64,
    /// Altitude change Δz_a* (m).
    pub climb: f64,
    /// Heading reference Ψ_a* (degrees from +x towards +y).
    pub heading_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motion {
    pub heading_deviation_sd_deg: f64,
    pub heading_deviation_limit_deg: f64,
}

/// Normalised closed-loop step responses sampled every `dt` over one action (Figure 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepResponse {
    pub dt: f64,
    /// The velocity loops' response to a step of the actions' largest speed (or smaller).
    pub velocity: Vec<f64>,
    /// Their response to a step of twice that, a reversal: slower where the tilt limit binds.
    /// Steps in between blend the two tables by their size.
    pub velocity_reversal: Vec<f64>,
    pub heading: Vec<f64>,
    pub altitude: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Observation {
    pub cell_size: Vec3,
    pub odometry_sd: Vec3,
    pub tag_sd: Vec3,
    /// The horizontal error of the observation module's prediction of an action's end pose
    /// against the dead reckoning at that end (m; the drift model's observation noise).
    pub prediction_sd: f64,
    pub front_camera: FrontCamera,
    pub down_camera: DownCamera,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrontCamera {
    /// Largest distance at which a tag is read (m).
    pub range: f64,
    pub horizontal_fov_deg: f64,
    pub vertical_fov_deg: f64,
    /// Largest angle between the tag's normal and the line of sight.
    pub max_incidence_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DownCamera {
    pub alpha_w: f64,
    pub alpha_h: f64,
    pub alpha_s: f64,
    /// Columns (across the width) and rows (along the height) of the image grid.
    pub image_cells: [u32; 2],
    /// The height the footprint's size and shift are taken from.
    pub footprint_height: FootprintHeight,
}

/// What multiplies the camera's α's: the paper's `z_a` (the UAV's altitude, the footprint on
/// the floor), or the UAV's height above the target, `z_a − z_t` (the footprint at the target's
/// plane, the geometry of a pinhole camera whose α's were measured on the floor).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FootprintHeight {
    Altitude,
    AboveTarget,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rewards {
    pub detection: f64,
    pub collision: f64,
    pub out_of_region: f64,
    #[serde(rename = "move")]
    pub move_cost: f64,
    pub discount: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Terminal {
    pub detection: bool,
    pub collision: bool,
    pub out_of_region: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Planner {
    /// Planning time per step T_P (s).
    pub planning_time: f64,
    pub rollout: Rollout,
    /// Use the model's heuristic value at new leaves instead of a rollout.
    pub heuristic: bool,
    /// Particles of the initial belief and the minimum kept after each update.
    pub particles: usize,
    /// Clearance the planner's model adds to the collision radius (m).
    pub safety_margin: f64,
    /// What ABT does with its tree when the environment changes.
    pub on_change: OnChange,
    /// How the planner's model treats the dead reckoning's error.
    pub odometry_model: OdometryModel,
    /// Under the drift model, how many of the dead reckoning's error sds the preferred
    /// rollouts keep off the obstacles.
    pub rollout_clearance: f64,
    /// The most steps a simulation goes below the root; without it the horizon is the smallest
    /// d with γ^d < 0.01, which γ = 1 does not have.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_depth: Option<usize>,
}

/// The planner's model of the odometry error: a state component that drifts with the
/// simulator's sensor biases between AR-tag fixes, or the paper's error drawn afresh at every
/// observation (Section 4.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OdometryModel {
    Drift,
    Independent,
}

/// ABT's handling of an environment change: revise the affected histories, discard the tree, or
/// revise only when at most half of the tree is affected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnChange {
    Revise,
    Reset,
    Auto,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rollout {
    Uniform,
    Preferred,
}

/// The built-in multirotor simulator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    pub max_tilt_deg: f64,
    pub max_tilt_rate_deg: f64,
    pub max_yaw_rate_deg: f64,
    /// m/s.
    pub max_climb_rate: f64,
    /// Linear drag of the horizontal velocity (1/s).
    pub drag: f64,
    /// Lag of the yaw rate behind its command (s).
    pub yaw_lag: f64,
    /// Lag of the climb rate behind its command (s).
    pub climb_lag: f64,
    /// Standard deviation of the horizontal disturbance acceleration (m/s²).
    pub disturbance_sd: f64,
    /// Correlation time of the disturbance (s).
    pub disturbance_tau: f64,
    /// Hover after take-off before the mission starts (s).
    pub hover_time: f64,
}

/// Noise and biases of the on-board sensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sensors {
    pub velocity_sd: f64,
    pub velocity_bias_sd: f64,
    pub heading_sd_deg: f64,
    pub heading_bias_sd_deg: f64,
    pub altitude_sd: f64,
    /// Where the simulator's tag fixes and target detections come from.
    pub camera: CameraMode,
    /// A navigation source beside the odometry (GNSS, visual-inertial odometry, motion capture):
    /// a horizontal position fix of this standard deviation per axis (m) in every reading,
    /// which holds the estimate. The simulator draws it about the true position; the MAVLink
    /// driver reads the autopilot's local position. Omitted: dead reckoning alone, as the
    /// paper's GPS-denied vehicle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_sd: Option<f64>,
    /// How long the navigation fix's error takes to wander off (s): a first-order Gauss–Markov
    /// error of correlation `exp(−t/τ)` over `t` seconds, as GNSS errors are modelled; 0 makes
    /// every reading's error independent (motion capture).
    pub position_correlation_time: f64,
}

/// `synthetic`: the cameras' geometry on the true pose (the paper's model); `rendered`: images
/// rendered from the true pose and read by `ubnav.perception`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraMode {
    Synthetic,
    Rendered,
}

impl Sensors {
    /// Sensors without noise or bias (for identification experiments and tests).
    pub fn perfect() -> Self {
        Self { velocity_sd: 0.0, velocity_bias_sd: 0.0, heading_sd_deg: 0.0, heading_bias_sd_deg: 0.0, altitude_sd: 0.0, camera: CameraMode::Synthetic, position_sd: None, position_correlation_time: 0.0 }
    }
}

/// The motion control module: four PID loops.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Control {
    /// Hz.
    pub rate: f64,
    pub velocity: PidGains,
    pub heading: PidGains,
    pub altitude: PidGains,
}

/// One PID loop. Units depend on the loop (see docs/scenarios.md); angles are degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidGains {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    pub output_limit: f64,
    pub integral_limit: f64,
    /// Time constant of the derivative's low-pass filter (s).
    pub derivative_filter: f64,
}

/// The mission runtime.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Runtime {
    /// Rate of the vehicle driver and the observation module (Hz).
    pub rate: f64,
    /// Flight time after which a mission is a timeout (s).
    pub time_limit: f64,
    /// Belief particles kept per step in mission records.
    pub record_particles: usize,
    /// Real time: the planner's search stops this long before the action ends (s), so that
    /// its answer is in by then; the runtime widens it to twice the worst overrun among the
    /// latest `overrun_window` answers, up to half the action.
    pub planning_margin: f64,
    /// How many of the latest real-time answers the margin's widening looks at: one slow
    /// answer (a loaded machine for a moment) shortens the searches after it only this long.
    pub overrun_window: usize,
}

/// The runtime's failsafes, the same for every vehicle driver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Failsafe {
    /// Time without a heartbeat from the vehicle after which it holds position and no new
    /// action starts (s).
    pub link_hold_after: f64,
    /// Time without a heartbeat after which the vehicle lands and the mission ends (s).
    pub link_land_after: f64,
    /// How far the estimated position may leave the flying region before the vehicle holds and
    /// lands (m).
    pub geofence_margin: f64,
}

/// How the MAVLink driver commands the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandPath {
    /// Body-frame velocity setpoints and the action's heading; the autopilot's velocity
    /// controller replaces the motion control module's velocity loops.
    Velocity,
    /// The motion control module's body rates and climb rate as attitude-rate setpoints.
    Rates,
}

/// The MAVLink vehicle driver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mavlink {
    pub command: CommandPath,
    /// The velocity path's acceleration feed-forward per m/s of velocity setpoint, the climb
    /// rate included (1/s): the airframe's linear drag per unit mass. Without it a velocity loop
    /// with little integral action leaves the vehicle short of its setpoint. 0 sends no
    /// acceleration.
    pub drag_feedforward: f64,
    /// Setpoints per second, streamed whatever the planner does (Hz).
    pub setpoint_rate: f64,
    /// How long to wait for the autopilot's first heartbeat (s).
    pub heartbeat_timeout: f64,
    /// How long to wait for a COMMAND_ACK (s).
    pub command_timeout: f64,
    /// How long setpoints stream before the switch to the offboard/guided mode (s).
    pub stream_before_mode: f64,
    /// Age after which the last velocity reading is stale (s): odometry then reads the vehicle
    /// as still.
    pub telemetry_timeout: f64,
    /// How long arming is retried while the autopilot is not ready (s).
    pub ready_timeout: f64,
    /// Take-off: done once within `takeoff_tolerance` (m) of the hover altitude for
    /// `takeoff_settle` (s) on end, given up after `takeoff_timeout` (s).
    pub takeoff_tolerance: f64,
    pub takeoff_settle: f64,
    pub takeoff_timeout: f64,
    /// The rates path on PX4: normalised thrust that hovers, and thrust per m/s of climb rate.
    pub hover_thrust: f64,
    pub climb_thrust: f64,
    /// The rates path on ArduCopter, whose thrust is a climb-rate demand: the climb and
    /// descent rates of thrust 1 and 0 (m/s; 0.5 holds).
    pub ardupilot_climb_up: f64,
    pub ardupilot_climb_down: f64,
    /// Without GPS (ArduCopter on optical flow and a rangefinder), the global position the
    /// autopilot's estimator is told is its origin (`SET_GPS_GLOBAL_ORIGIN`): latitude and
    /// longitude (degrees), altitude (m above mean sea level). It waits for one before arming.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gps_origin: Option<Vec3>,
    /// The autopilot's local NED origin in world coordinates (m). Omitted: the MAVLink driver
    /// puts it where the vehicle stands as its climb begins, at `uav.start` on the floor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<Vec3>,
}

impl Mavlink {
    /// The local NED origin in world coordinates until the climb begins (see `origin`).
    pub fn origin(&self, uav: &Uav) -> Vec3 {
        self.origin.unwrap_or([uav.start[0], uav.start[1], 0.0])
    }
}

/// A change of the environment during the mission: `time` seconds after the mission starts, the
/// runtime applies `change` to the world and to the planner (ABT revises its policy).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScheduledChange {
    /// Seconds from the start of the mission.
    pub time: f64,
    #[serde(flatten)]
    pub change: Change,
}

/// A change of the environment (`kind` in files): obstacles appear, move or disappear, AR tags
/// change, or new information moves the target prior.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Change {
    /// A new obstacle, with its AR tags if any.
    AddObstacle {
        name: String,
        min: Vec3,
        max: Vec3,
        #[serde(default)]
        tags: Vec<Tag>,
    },
    /// An obstacle moved to a new box; its tags keep their place on it.
    MoveObstacle { name: String, min: Vec3, max: Vec3 },
    RemoveObstacle { name: String },
    /// The AR tags of an obstacle replaced (tags added, removed, moved or renumbered).
    SetTags { obstacle: String, tags: Vec<Tag> },
    /// A new target prior: its mean and, if given, its standard deviation per axis (m).
    TargetPrior {
        mean: Vec3,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sd: Option<Vec3>,
    },
}
