"""Camera calibrations: the pinhole intrinsics and distortion of OpenCV, read from and written to
OpenCV FileStorage YAML (``camera_matrix``, ``distortion_coefficients``, ``image_width``,
``image_height``) and ROS ``camera_info`` YAML, and measured from board images with
:func:`calibrate` (chessboard or ChArUco)."""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np
from ruamel.yaml import YAML, YAMLError


class PerceptionError(ValueError):
    """Input perception cannot use; the message names the file (and field)."""


class CalibrationError(PerceptionError):
    """A calibration file that cannot be used; the message names the file and the field."""


class ImageError(PerceptionError):
    """An image that cannot be read; the message names the file."""


@dataclass(frozen=True)
class Calibration:
    """A calibrated camera: ``matrix`` (3 × 3), ``distortion`` (OpenCV's k1 k2 p1 p2 [k3 ...]),
    the image size it holds for, and the reprojection error (pixels) when it was measured."""

    matrix: np.ndarray
    distortion: np.ndarray
    width: int
    height: int
    rms: float | None = None

    @classmethod
    def ideal(cls, width: int, height: int, tan_half_x: float, tan_half_y: float) -> "Calibration":
        """A distortion-free pinhole whose half fields of view have these tangents, the
        principal point at the image centre."""
        fx, fy = width / 2.0 / tan_half_x, height / 2.0 / tan_half_y
        matrix = np.array([[fx, 0.0, (width - 1) / 2.0], [0.0, fy, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
        return cls(matrix, np.zeros(5), width, height)

    def tan_half_fov(self) -> tuple[float, float]:
        """The tangents of the half fields of view across and along the image, at the centre."""
        return self.width / 2.0 / self.matrix[0, 0], self.height / 2.0 / self.matrix[1, 1]

    def scaled_to(self, width: int, height: int) -> "Calibration":
        """The calibration of the same lens at another resolution of the same aspect."""
        sx, sy = width / self.width, height / self.height
        m = self.matrix.copy()
        m[0] *= sx
        m[1] *= sy
        return Calibration(m, self.distortion.copy(), width, height, self.rms)

    def save(self, path: str | Path, form: str = "opencv") -> None:
        """Writes the calibration as ``form`` "opencv" (FileStorage YAML) or "ros" (camera_info)."""
        path = Path(path)
        if form == "opencv":
            fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
            fs.write("image_width", self.width)
            fs.write("image_height", self.height)
            fs.write("camera_matrix", self.matrix)
            fs.write("distortion_coefficients", self.distortion.reshape(1, -1))
            if self.rms is not None:
                fs.write("avg_reprojection_error", float(self.rms))
            fs.release()
        elif form == "ros":
            d = [float(v) for v in self.distortion.ravel()]
            info = {
                "image_width": self.width,
                "image_height": self.height,
                "camera_name": path.stem,
                "camera_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in self.matrix.ravel()]},
                "distortion_model": "plumb_bob" if len(d) <= 5 else "rational_polynomial",
                "distortion_coefficients": {"rows": 1, "cols": len(d), "data": d},
                "rectification_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in np.eye(3).ravel()]},
                "projection_matrix": {"rows": 3, "cols": 4, "data": [float(v) for v in np.hstack([self.matrix, np.zeros((3, 1))]).ravel()]},
            }
            buf = io.StringIO()
            YAML(typ="safe", pure=True).dump(info, buf)
            path.write_text(buf.getvalue())
        else:
            raise ValueError(f"calibration format must be 'opencv' or 'ros', got {form!r}")


def load_calibration(path: str | Path) -> Calibration:
    """Reads an OpenCV FileStorage or ROS camera_info YAML file; a :class:`CalibrationError`
    names the file and the field that is missing or wrong."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise CalibrationError(f"{path}: cannot be read: {e.strerror or e}") from None
    if text.lstrip().startswith("%YAML"):
        return _check(path, *_read_filestorage(path))
    try:
        doc = YAML(typ="safe", pure=True).load(text)
    except YAMLError as e:
        raise CalibrationError(f"{path}: not YAML: {' '.join(str(e).split())}") from None
    if not isinstance(doc, dict):
        raise CalibrationError(f"{path}: not a calibration file (a YAML mapping with camera_matrix, distortion_coefficients, image_width, image_height)")
    return _check(path, *_read_ros(path, doc))


def _read_filestorage(path: Path):
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except cv2.error as e:
        raise CalibrationError(f"{path}: not an OpenCV FileStorage file: {' '.join(str(e).split())[-200:]}") from None

    def node(name: str):
        n = fs.getNode(name)
        if n.empty():
            raise CalibrationError(f"{path}: field {name} is missing")
        return n

    def matrix(name: str) -> np.ndarray:
        m = node(name).mat()
        if m is None:
            raise CalibrationError(f"{path}: field {name} must be an opencv-matrix")
        return m

    try:
        return matrix("camera_matrix"), matrix("distortion_coefficients"), node("image_width").real(), node("image_height").real()
    finally:
        fs.release()


def _read_ros(path: Path, doc: dict):
    def field(name: str):
        if name not in doc:
            raise CalibrationError(f"{path}: field {name} is missing")
        return doc[name]

    def matrix(name: str, rows: int | None) -> np.ndarray:
        m = field(name)
        data = m.get("data") if isinstance(m, dict) else m
        if not isinstance(data, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in data):
            raise CalibrationError(f"{path}: field {name} must hold a list of numbers in `data`")
        a = np.array(data, float)
        return a.reshape(rows, -1) if rows and a.size % rows == 0 else a

    return matrix("camera_matrix", 3), matrix("distortion_coefficients", None), field("image_width"), field("image_height")


def _check(path: Path, matrix, distortion, width, height) -> Calibration:
    for name, v in (("image_width", width), ("image_height", height)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v != int(v) or not 1 <= v <= 65535:
            raise CalibrationError(f"{path}: field {name} must be a whole number of pixels from 1 to 65535, got {v!r}")
    m = np.asarray(matrix, float)
    if m.shape != (3, 3):
        raise CalibrationError(f"{path}: field camera_matrix must be 3 × 3, got {m.size} values")
    fx, fy, cx, cy = m[0, 0], m[1, 1], m[0, 2], m[1, 2]
    if not (np.all(np.isfinite(m)) and fx > 0 and fy > 0 and m[2, 2] == 1 and m[1, 0] == 0 and m[2, 0] == 0 and m[2, 1] == 0):
        raise CalibrationError(f"{path}: field camera_matrix must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0, got {m.tolist()}")
    if not (0 <= cx <= width and 0 <= cy <= height):
        raise CalibrationError(f"{path}: field camera_matrix has its principal point ({cx:g}, {cy:g}) outside the {int(width)} × {int(height)} image")
    d = np.asarray(distortion, float).ravel()
    if d.size not in (4, 5, 8, 12, 14) or not np.all(np.isfinite(d)):
        raise CalibrationError(f"{path}: field distortion_coefficients must hold 4, 5, 8, 12 or 14 finite numbers (OpenCV's k1 k2 p1 p2 [k3 ...]), got {d.size}")
    return Calibration(m, d, int(width), int(height))


def fov_warnings(calibration: Calibration, expected: tuple[float, float], names: tuple[str, str], tolerance: float = 0.05) -> list[str]:
    """Where the calibration's fields of view (as the tangents of the half angles) disagree
    with the planner's by more than ``tolerance`` (relative)."""
    out = []
    for got, want, name in zip(calibration.tan_half_fov(), expected, names):
        if abs(got - want) > tolerance * want:
            out.append(f"{name} is {math.degrees(2 * math.atan(want)):.1f}° but the calibration's is {math.degrees(2 * math.atan(got)):.1f}°: the planner's model of what the camera sees is off")
    return out


BOARDS = ("chessboard", "charuco")


def calibrate(images: Sequence[str | Path], *, board: str = "chessboard", columns: int = 9, rows: int = 6, square: float = 0.025, marker: float | None = None, dictionary: str = "DICT_4X4_50") -> tuple[Calibration, list[str]]:
    """Measures a calibration from images of a board: a chessboard of ``columns`` × ``rows``
    inner corners, or a ChArUco board of ``columns`` × ``rows`` squares with markers of side
    ``marker`` (m) from ``dictionary``; ``square`` is the square's side (m). Returns the
    calibration (with its RMS reprojection error) and the images the board was not found in."""
    if board not in BOARDS:
        raise ValueError(f"--board must be one of {', '.join(BOARDS)}, got {board!r}")
    object_points, image_points, skipped, size = [], [], [], None
    charuco = None
    if board == "charuco":
        from ubnav.perception.detect import aruco_dictionary

        charuco = cv2.aruco.CharucoDetector(cv2.aruco.CharucoBoard((columns, rows), square, marker or square * 0.75, aruco_dictionary(dictionary)))
    pattern = np.zeros((columns * rows, 3), np.float32)
    pattern[:, :2] = np.mgrid[0:columns, 0:rows].T.reshape(-1, 2) * square
    for path in images:
        grey = read_grey(path)
        if size is None:
            size = grey.shape[::-1]
        elif grey.shape[::-1] != size:
            raise ImageError(f"{path}: the image is {grey.shape[1]} × {grey.shape[0]}, the first was {size[0]} × {size[1]}")
        if charuco is not None:
            corners, ids, _, _ = charuco.detectBoard(grey)
            if ids is None or len(ids) < 6:
                skipped.append(str(path))
                continue
            obj, img = charuco.getBoard().matchImagePoints(corners, ids)
        else:
            found, corners = cv2.findChessboardCorners(grey, (columns, rows), cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
            if not found:
                skipped.append(str(path))
                continue
            img = cv2.cornerSubPix(grey, corners, (5, 5), (-1, -1), (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 1e-3))
            obj = pattern
        object_points.append(np.asarray(obj, np.float32).reshape(-1, 3))
        image_points.append(np.asarray(img, np.float32).reshape(-1, 2))
    if len(object_points) < 3:
        raise CalibrationError(f"the {board} board was found in {len(object_points)} of {len(images)} images; calibration needs at least 3 (check --columns, --rows and --board)")
    rms, matrix, distortion, _, _ = cv2.calibrateCamera(object_points, image_points, size, None, None)
    return Calibration(matrix, distortion.ravel(), size[0], size[1], float(rms)), skipped


def read_grey(path: str | Path) -> np.ndarray:
    """An image file as a grey image; an :class:`ImageError` names a file that is not one."""
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        why = "no such file" if not Path(path).exists() else "not an image OpenCV can read"
        raise ImageError(f"{path}: {why}")
    return image
