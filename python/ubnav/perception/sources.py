"""Image sources for real flights and replays, each an iterable of ``(time, image)`` (seconds,
BGR): a video device or file (OpenCV ``VideoCapture``), a folder of images, or a ROS 2 bag's
image topic (``sensor_msgs/msg/Image`` or ``CompressedImage``, read with rosbags).
:func:`write_image_bag` writes frames as such a topic."""

from __future__ import annotations

import time as clock
from collections.abc import Iterable, Iterator
from pathlib import Path

import cv2
import numpy as np

from ubnav.perception.calibration import ImageError

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm"}


class VideoSource:
    """A video device (its number) or file; times from the stream's own clock when it has
    one, else from the wall clock since opening."""

    def __init__(self, spec: str | int):
        self.spec = spec
        self.capture = cv2.VideoCapture(int(spec) if str(spec).isdigit() else str(spec))
        if not self.capture.isOpened():
            raise ImageError(f"{spec}: cannot be opened as a video device or file")

    def __iter__(self) -> Iterator[tuple[float, np.ndarray]]:
        start = clock.monotonic()
        while True:
            ok, image = self.capture.read()
            if not ok:
                return
            ms = self.capture.get(cv2.CAP_PROP_POS_MSEC)
            yield (ms / 1000.0 if ms > 0 else clock.monotonic() - start), image

    def close(self) -> None:
        self.capture.release()


class FolderSource:
    """The images of a folder in name order, ``period`` seconds apart."""

    def __init__(self, folder: str | Path, period: float = 1.0 / 15.0):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise ImageError(f"{folder}: not a folder of images")
        self.paths = sorted(p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self.paths:
            raise ImageError(f"{folder}: holds no images ({', '.join(sorted(IMAGE_SUFFIXES))})")
        self.period = period

    def __iter__(self) -> Iterator[tuple[float, np.ndarray]]:
        for i, path in enumerate(self.paths):
            image = cv2.imread(str(path), cv2.IMREAD_COLOR)
            if image is None:
                raise ImageError(f"{path}: not an image OpenCV can read")
            yield i * self.period, image


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


class RosBagSource:
    """The images of ``topic`` in the ROS 2 bag at ``path``, times from their header stamps."""

    def __init__(self, path: str | Path, topic: str):
        self.path, self.topic = Path(path), topic
        if not self.path.exists():
            raise ImageError(f"{path}: no such ROS 2 bag")

    def __iter__(self) -> Iterator[tuple[float, np.ndarray]]:
        from rosbags.highlevel import AnyReader

        with AnyReader([self.path], default_typestore=_typestore()) as reader:
            connections = [c for c in reader.connections if c.topic == self.topic]
            if not connections:
                topics = sorted({c.topic for c in reader.connections})
                raise ImageError(f"{self.path}: no topic {self.topic} (topics: {', '.join(topics)})")
            for connection, _, raw in reader.messages(connections=connections):
                msg = reader.deserialize(raw, connection.msgtype)
                yield msg.header.stamp.sec + msg.header.stamp.nanosec / 1e9, image_of(msg, f"{self.path}:{self.topic}")


def image_of(msg, where: str) -> np.ndarray:
    """A ``sensor_msgs`` Image or CompressedImage as a BGR image."""
    if hasattr(msg, "format"):
        image = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise ImageError(f"{where}: a CompressedImage that does not decode")
        return image
    data = np.frombuffer(bytes(msg.data), np.uint8)
    channels = {"mono8": 1, "bgr8": 3, "rgb8": 3}.get(msg.encoding)
    if channels is None:
        raise ImageError(f"{where}: image encoding {msg.encoding} is not mono8, bgr8 or rgb8")
    image = data.reshape(msg.height, msg.step)[:, : msg.width * channels].reshape(msg.height, msg.width, channels)
    if msg.encoding == "mono8":
        return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    return image[..., ::-1].copy() if msg.encoding == "rgb8" else image.copy()


def write_image_bag(path: str | Path, frames: Iterable[tuple[str, float, np.ndarray]], frame_ids: dict[str, str] | None = None) -> list[str]:
    """Writes ``(topic, time, image)`` frames (BGR) as ``sensor_msgs/msg/Image`` (bgr8) topics of
    a new ROS 2 bag; returns the topics."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = _typestore()
    t = store.types
    connections = {}
    with Writer(Path(path), version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
        for topic, time, image in frames:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, "sensor_msgs/msg/Image", typestore=store)
            ns = int(round(time * 1e9))
            header = t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=(frame_ids or {}).get(topic, topic.strip("/").replace("/", "_")))
            h, w = image.shape[:2]
            msg = t["sensor_msgs/msg/Image"](header=header, height=h, width=w, encoding="bgr8", is_bigendian=0, step=w * 3, data=np.ascontiguousarray(image).reshape(-1))
            writer.write(connections[topic], ns, store.serialize_cdr(msg, "sensor_msgs/msg/Image"))
    return list(connections)


def open_source(spec: str):
    """A source from its command-line form: a device number, a video file, a folder of images,
    or ``BAG:TOPIC`` for a ROS 2 bag's image topic."""
    if spec.isdigit():
        return VideoSource(int(spec))
    path = Path(spec)
    if path.is_dir() and not (path / "metadata.yaml").exists():
        return FolderSource(path)
    if path.exists():
        return VideoSource(spec)
    bag, sep, topic = spec.rpartition(":")
    if sep and topic.startswith("/"):
        return RosBagSource(bag, topic)
    raise ImageError(f"{spec}: no such device, video file, image folder or BAG:/TOPIC")
