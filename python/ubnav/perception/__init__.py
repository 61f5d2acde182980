"""Perception: the AR tags and the target read from camera images with OpenCV's ArUco module
(docs/perception.md).

- :mod:`~ubnav.perception.calibration`: camera calibrations (OpenCV FileStorage and ROS
  camera_info YAML), measured from board images.
- :mod:`~ubnav.perception.detect`: markers with sub-pixel corners and ``SOLVEPNP_IPPE_SQUARE``
  poses, tag fixes with their uncertainty, colour blobs.
- :mod:`~ubnav.perception.scenario`: a scenario's tags, cameras and target, and what an image
  of either camera tells.
- :mod:`~ubnav.perception.render`: the rendered camera of the simulator.
- :mod:`~ubnav.perception.cameras`: the cameras a mission flies with, rendered or live.
- :mod:`~ubnav.perception.sources`: video devices and files, image folders, ROS 2 bags.
- :mod:`~ubnav.perception.frames`: the frame conventions, in one place.
"""

from ubnav.perception.calibration import Calibration, CalibrationError, ImageError, PerceptionError, calibrate, load_calibration
from ubnav.perception.cameras import LiveCameras, RenderedCameras
from ubnav.perception.detect import MarkerDetection, PoseFix, TagDetector, TargetDetection
from ubnav.perception.scenario import ScenarioPerception
from ubnav.perception.sources import FolderSource, RosBagSource, VideoSource, open_source, write_image_bag

__all__ = [
    "Calibration",
    "CalibrationError",
    "FolderSource",
    "ImageError",
    "LiveCameras",
    "MarkerDetection",
    "PerceptionError",
    "PoseFix",
    "RenderedCameras",
    "RosBagSource",
    "ScenarioPerception",
    "TagDetector",
    "TargetDetection",
    "VideoSource",
    "calibrate",
    "load_calibration",
    "open_source",
    "write_image_bag",
]
