"""Camera batons: a webcam (``camera:N``) or a recorded video
(``video:FILE``) watching the conductor's hand or baton tip, with OpenCV.

No model is downloaded at run time, so the trackers are the ones a camera
needs no training for (:data:`TRACKERS`):

- ``bright``: the brightest blob (an LED baton tip, a white glove under a
  spot): pixels at or above ``threshold`` grey;
- ``colour``: a coloured marker (a glove, a ball on the baton), pixels
  within an HSV range;
- ``motion``: what moves, frame to frame (any hand in front of a still
  background); the highest moving point, where a baton tip or a hand is.

Each frame with a point found is one ``sample`` event, the point in frame
fractions (x to the right, y up, so the follower's height is up; it learns
the scale itself). A frame without one sends nothing, which is how the
follower knows the tracker lost the hand. A video's samples are on the
video's own clock (frame ``k`` at ``k / fps``); a webcam's are stamped when
the frame arrives. The adapter keeps a small grey preview of the last frame
and the tracked point for the console (:attr:`CameraBaton.preview`)."""

from __future__ import annotations

import glob
import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from aria.errors import FileError
from aria.intelligence.devices.base import Adapter, DeviceLost
from aria.intelligence.devices.events import Event

if TYPE_CHECKING:
    from aria.intelligence.devices.log import FileSource

TRACKERS = ("bright", "colour", "motion")


@dataclass(frozen=True)
class TrackerSettings:
    """How a camera finds the point (the ``[device]`` table of a camera profile)."""

    tracker: str = "bright"
    threshold: int = 200                      # bright: grey level of the marker (0..255)
    hsv_low: tuple[int, int, int] = (0, 120, 120)     # colour: OpenCV HSV (hue 0..179)
    hsv_high: tuple[int, int, int] = (10, 255, 255)
    motion_threshold: int = 25                # motion: grey change that counts as moving
    min_area: int = 3                         # pixels: smaller blobs are noise
    mirror: bool = False                      # a webcam facing the conductor: flip left and right
    width: int = 640                          # webcam capture size asked for
    height: int = 480
    preview_width: int = 160

    def __post_init__(self) -> None:
        if self.tracker not in TRACKERS:
            raise ValueError(f"tracker must be one of {', '.join(TRACKERS)}, got {self.tracker!r}")
        if not 0 <= int(self.threshold) <= 255 or not 0 <= int(self.motion_threshold) <= 255:
            raise ValueError("threshold and motion_threshold are grey levels 0..255")
        if int(self.min_area) < 1:
            raise ValueError("min_area must be at least 1 pixel")

    @classmethod
    def from_device(cls, device: dict[str, Any]) -> "TrackerSettings":
        known = {f for f in cls.__dataclass_fields__}
        kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in device.items() if k in known}
        return cls(**kwargs)


class PointTracker:
    """Frames in, the tracked point out: ``(x, y)`` in frame fractions with
    y *down* (image rows), or None. Keeps the previous frame for ``motion``."""

    def __init__(self, settings: TrackerSettings = TrackerSettings()):
        import cv2
        self._cv2 = cv2
        self.settings = settings
        self._previous: np.ndarray | None = None

    def mask(self, frame: np.ndarray) -> np.ndarray | None:
        cv2, s = self._cv2, self.settings
        grey = frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        if s.tracker == "bright":
            return (grey >= s.threshold).astype(np.uint8)
        if s.tracker == "colour":
            if frame.ndim == 2:
                return None
            hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
            return (cv2.inRange(hsv, np.array(s.hsv_low, np.uint8), np.array(s.hsv_high, np.uint8)) > 0).astype(np.uint8)
        blurred = cv2.GaussianBlur(grey, (5, 5), 0)
        previous, self._previous = self._previous, blurred
        if previous is None or previous.shape != blurred.shape:
            return None
        return (cv2.absdiff(blurred, previous) >= s.motion_threshold).astype(np.uint8)

    def find(self, frame: np.ndarray) -> tuple[float, float] | None:
        cv2, s = self._cv2, self.settings
        m = self.mask(frame)
        if m is None or int(m.sum()) < s.min_area:
            return None
        count, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
        if count < 2:
            return None
        big = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        if stats[big, cv2.CC_STAT_AREA] < s.min_area:
            return None
        ys, xs = np.nonzero(labels == big)
        if s.tracker == "motion":
            # the top of what moves: a baton tip or the hand above the arm
            top = ys <= ys.min() + max(2, 0.05 * m.shape[0])
            xs, ys = xs[top], ys[top]
        h, w = m.shape
        x = (float(xs.mean()) + 0.5) / w
        y = (float(ys.mean()) + 0.5) / h
        return (1.0 - x if s.mirror else x), y


def quiet_opencv() -> None:
    """OpenCV's own warnings (a camera it cannot open prints two) stay out of
    the console: the adapter says what went wrong in one line."""
    try:
        from cv2.utils import logging as cv_logging
        cv_logging.setLogLevel(cv_logging.LOG_LEVEL_ERROR)
    except (ImportError, AttributeError):
        pass


def sample_event(t: float, source: str, point: tuple[float, float]) -> Event:
    """A tracked point (y down) as a baton sample (y up)."""
    x, y = point
    return Event(t, source, "sample", {"pos": [round(x, 6), round(-y, 6), 0.0]})


def read_video_file(path: str | Path, settings: TrackerSettings = TrackerSettings()) -> "FileSource":
    """Every frame of a video tracked: the samples on the video's own clock."""
    import cv2

    from aria.intelligence.devices.log import FileSource
    path = Path(path)
    if not path.is_file():
        raise FileError.single(path, 0, "no such video file")
    quiet_opencv()
    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise FileError.single(path, 0, "cannot open as a video (OpenCV/FFmpeg could not decode it)")
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        if not 1.0 <= fps <= 1000.0:
            raise FileError.single(path, 0, f"the video says {fps:g} frames per second: no time base")
        tracker = PointTracker(settings)
        events, frames, lost = [], 0, 0
        name = f"video:{path.name}"
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            point = tracker.find(frame)
            if point is None:
                lost += 1
            else:
                events.append(sample_event(frames / fps, name, point))
            frames += 1
    finally:
        cap.release()
    if frames == 0:
        raise FileError.single(path, 0, "the video has no frames")
    return FileSource(events, 0, {"source": str(path), "fps": fps, "frames": frames, "untracked_frames": lost,
                                  "tracker": settings.tracker})


@dataclass
class Preview:
    """What the console draws: a small grey frame and the point (frame fractions, y down)."""

    image: np.ndarray | None = None
    point: tuple[float, float] | None = None
    at: float = 0.0
    frames: int = 0
    tracked: int = 0
    history: list[tuple[float, float]] = field(default_factory=list)


class CameraBaton(Adapter):
    """A webcam as a baton. ``opener`` makes the capture (``cv2.VideoCapture``
    by default; tests hand in their own). Missing, busy or unplugged, it
    raises :class:`DeviceLost` with one clear line, and the runner reopens
    it with backoff when it returns."""

    kind = "camera"

    def __init__(self, index: int | str, settings: TrackerSettings = TrackerSettings(), name: str | None = None,
                 clock: Callable[[], float] = time.monotonic, opener: Callable[[Any], Any] | None = None):
        super().__init__(name or f"camera:{index}", clock)
        self.index = index
        self.settings = settings
        self.opener = opener
        self.cap: Any = None
        self.tracker: PointTracker | None = None
        self.preview = Preview()

    def _open_capture(self) -> Any:
        import cv2
        quiet_opencv()
        if self.opener is not None:
            return self.opener(self.index)
        cap = cv2.VideoCapture(self.index)
        if cap.isOpened():
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, self.settings.width)
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self.settings.height)
        return cap

    def open(self) -> None:
        try:
            cap = self._open_capture()
        except Exception as exc:   # OpenCV raises cv2.error for some backends
            raise DeviceLost(f"{self.name}: cannot open: {exc}") from None
        if cap is None or not cap.isOpened():
            if cap is not None:
                cap.release()
            where = f" (/dev/video{self.index} does not exist)" if isinstance(self.index, int) and \
                os.name == "posix" and not os.path.exists(f"/dev/video{self.index}") else " (missing or busy)"
            raise DeviceLost(f"{self.name}: no camera{where}")
        self.cap = cap
        self.tracker = PointTracker(self.settings)

    def read(self, timeout: float) -> list[Event]:
        if self.cap is None:
            raise DeviceLost(f"{self.name}: not open")
        ok, frame = self.cap.read()
        now = self.clock()
        if not ok or frame is None:
            raise DeviceLost(f"{self.name}: no frame (unplugged?)")
        self.stats.records += 1
        point = self.tracker.find(frame)
        self._update_preview(frame, point, now)
        if point is None:
            return []
        return [sample_event(now, self.name, point)]

    def _update_preview(self, frame: np.ndarray, point: tuple[float, float] | None, now: float) -> None:
        import cv2
        p = self.preview
        p.frames += 1
        h, w = frame.shape[:2]
        pw = self.settings.preview_width
        small = cv2.resize(frame, (pw, max(1, round(h * pw / w))), interpolation=cv2.INTER_AREA)
        p.image = small if small.ndim == 2 else cv2.cvtColor(small, cv2.COLOR_BGR2GRAY)
        if self.settings.mirror:
            p.image = p.image[:, ::-1]
        p.point, p.at = point, now
        if point is not None:
            p.tracked += 1
            p.history = (p.history + [point])[-30:]

    def close(self) -> None:
        cap, self.cap = self.cap, None
        if cap is not None:
            try:
                cap.release()
            except Exception:
                pass


def list_cameras() -> list[dict]:
    """The video devices the system has (Linux: ``/dev/video*`` with their
    names from sysfs), without opening them (opening a busy camera can
    stall)."""
    out = []
    for dev in sorted(glob.glob("/dev/video*"), key=lambda d: int(re.sub(r"\D", "", d) or 0)):
        number = re.sub(r"\D", "", dev)
        name_file = Path(f"/sys/class/video4linux/video{number}/name")
        try:
            name = name_file.read_text().strip()
        except OSError:
            name = ""
        out.append({"device": dev, "baton": f"camera:{number}", "name": name})
    return out
