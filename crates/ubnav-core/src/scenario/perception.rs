//! The `[perception]` section: how the AR tags and the target look to a camera, and the two
//! cameras that see them (calibration, mounting on the body, resolution, frame rate), with the
//! rendered images' noise. Python's `ubnav.perception` detects from images with these; the core
//! only validates them, so a bad key fails when the scenario loads, naming the field.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perception {
    /// Side length (m) of a tag's black square, unless the tag gives its own `size`.
    pub tag_size: f64,
    /// The ArUco dictionary of the tags, unless a tag gives its own (OpenCV's name).
    pub dictionary: String,
    /// A tag fix's heading standard deviation when read head-on at
    /// `observation.front_camera.range` (degrees); its position's is `observation.tag_sd`.
    pub fix_heading_sd_deg: f64,
    pub target: TargetLook,
    pub front_camera: CameraSetup,
    pub down_camera: CameraSetup,
    pub render: Render,
}

impl Perception {
    /// The cameras' relative calibration paths taken from `dir`, made absolute (against the
    /// working directory when `dir` is relative).
    pub(super) fn resolve_files(&mut self, dir: &std::path::Path) {
        for camera in [&mut self.front_camera, &mut self.down_camera] {
            let path = std::path::Path::new(&camera.calibration);
            if !camera.calibration.is_empty() && path.is_relative() {
                let joined = dir.join(path);
                camera.calibration = std::path::absolute(&joined).unwrap_or(joined).display().to_string();
            }
        }
    }
}

/// What marks the search target in the downward image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetLook {
    pub kind: TargetKind,
    /// The marker's id (kind "marker", in `perception.dictionary`).
    pub marker_id: u32,
    /// The marker's side length or the blob's diameter (m).
    pub size: f64,
    /// The blob's colour, RGB 0–255 (kind "colour").
    pub colour: [u8; 3],
    /// Largest distance (RGB) from `colour` a blob pixel may have.
    pub colour_tolerance: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetKind {
    Marker,
    Colour,
}

/// One camera: its calibration and how it sits on the body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSetup {
    /// An OpenCV FileStorage or ROS camera_info YAML file (a relative path is taken from the
    /// scenario file's directory, see [`super::Scenario::load`]); empty: an ideal pinhole (no
    /// distortion) with the paper's fields of view at `resolution`.
    pub calibration: String,
    /// The optical centre on the body (forward, left, up), m.
    pub position: [f64; 3],
    /// The optical axis: yaw left of the body's forward axis and pitch down from it (front
    /// camera) or, for the downward camera, pitch forward from straight down (degrees).
    pub yaw_deg: f64,
    pub pitch_deg: f64,
    /// Image width and height (pixels).
    pub resolution: [u32; 2],
    /// Frames per second.
    pub rate: f64,
}

/// Image degradation of the rendered cameras.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Render {
    /// Gaussian pixel noise (grey levels, 0–255).
    pub noise_sd: f64,
    /// Gaussian blur (pixels, standard deviation; 0: none).
    pub blur_sd: f64,
    /// Exposure gain of every frame, and its frame-to-frame standard deviation.
    pub exposure: f64,
    pub exposure_sd: f64,
}

/// ArUco dictionaries by OpenCV's name and how many markers each holds.
pub const DICTIONARIES: &[(&str, u32)] = &[
    ("DICT_4X4_50", 50),
    ("DICT_4X4_100", 100),
    ("DICT_4X4_250", 250),
    ("DICT_4X4_1000", 1000),
    ("DICT_5X5_50", 50),
    ("DICT_5X5_100", 100),
    ("DICT_5X5_250", 250),
    ("DICT_5X5_1000", 1000),
    ("DICT_6X6_50", 50),
    ("DICT_6X6_100", 100),
    ("DICT_6X6_250", 250),
    ("DICT_6X6_1000", 1000),
    ("DICT_7X7_50", 50),
    ("DICT_7X7_100", 100),
    ("DICT_7X7_250", 250),
    ("DICT_7X7_1000", 1000),
    ("DICT_ARUCO_ORIGINAL", 1024),
    ("DICT_APRILTAG_16h5", 30),
    ("DICT_APRILTAG_25h9", 35),
    ("DICT_APRILTAG_36h10", 2320),
    ("DICT_APRILTAG_36h11", 587),
    ("DICT_ARUCO_MIP_36h12", 250),
];

/// The number of markers in dictionary `name`, or why it is not one.
pub fn dictionary_size(name: &str) -> Result<u32, String> {
    DICTIONARIES.iter().find(|(n, _)| *n == name).map(|(_, size)| *size).ok_or_else(|| {
        let names: Vec<&str> = DICTIONARIES.iter().map(|(n, _)| *n).collect();
        format!("`{name}` is not an ArUco dictionary (one of {})", names.join(", "))
    })
}
