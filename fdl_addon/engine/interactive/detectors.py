"""Face detectors for "Following Faces": OpenCV's YuNet (the default) and the paper's Viola–Jones.

Both scale a frame down to ``detect_width`` pixels before looking (detection cost grows with the
pixels, and the tracker needs the face's place, not its detail) and report boxes in full-frame
pixels. The width is chosen so that faces down to about 4 % of the frame width stay findable:

- :class:`YunetDetector` — ``cv2.FaceDetectorYN`` with the YuNet model shipped in
  ``engine/data/yunet/`` (MIT licence, see the SOURCES file there). It finds faces from about
  10 px, turned faces and faces in profile, and scores each one. The default: on the real videos of
  ``tests/data/video/`` it finds more of the faces a person sees with fewer false ones
  (``bench/tracker.py`` prints the count).
- :class:`HaarDetector` — the frontal Haar cascade (Viola–Jones, as in the paper's case study).

:func:`make_detector` builds one by name (``DETECTORS``). OpenCV is imported inside functions only.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

from ..errors import FDLInputError
from .gaze import Face

CASCADE_FILE = "haarcascade_frontalface_default.xml"
YUNET_MODEL = Path(__file__).resolve().parents[1] / "data" / "yunet" / "face_detection_yunet_2023mar.onnx"

#: Detector names for options (``pursuit --detector``, the Blender operator); the first is the default.
DETECTORS = ("yunet", "haar")
DEFAULT_DETECTOR = DETECTORS[0]


def cv2_module():
    """``cv2``, or an FDLInputError saying which package provides it."""
    try:
        import cv2
    except ImportError as exc:      # pragma: no cover - the dependency is declared
        raise FDLInputError("face tracking needs OpenCV (opencv-contrib-python-headless)") from exc
    return cv2


@contextmanager
def opencv_quiet():
    """OpenCV's own log messages silenced (we report failures ourselves). OpenCV 4 has
    ``cv2.setLogLevel``, OpenCV 5 ``cv2.utils.logging.setLogLevel``."""
    cv2 = cv2_module()
    api = cv2 if hasattr(cv2, "setLogLevel") else getattr(getattr(cv2, "utils", None), "logging", None)
    if api is None or not hasattr(api, "getLogLevel"):
        yield
        return
    old = api.getLogLevel()
    api.setLogLevel(0)                  # LOG_LEVEL_SILENT
    try:
        yield
    finally:
        api.setLogLevel(old)


def _scaled(frame, detect_width: int):
    """``frame`` at most ``detect_width`` pixels wide, and the factor back to full-frame pixels."""
    cv2 = cv2_module()
    height, width = frame.shape[:2]
    if not detect_width or width <= detect_width:
        return frame, 1.0
    scale = width / detect_width
    size = (detect_width, max(1, int(round(height / scale))))
    return cv2.resize(frame, size, interpolation=cv2.INTER_AREA), scale


class HaarDetector:
    """The Haar cascade frontal face detector (Viola–Jones). Its window starts at 24 px, so at
    the default detect width of 640 it keeps faces down to 24/640 ≈ 4 % of the frame width. No
    histogram equalisation: on plain backgrounds it costs more false detections than it gains."""

    name = "haar"

    def __init__(self, scale_factor: float = 1.15, min_neighbors: int = 4, min_size: int = 24,
                 detect_width: int = 640):
        cv2 = cv2_module()
        path = os.path.join(cv2.data.haarcascades, CASCADE_FILE)
        self._cascade = cv2.CascadeClassifier(path)
        if self._cascade.empty():
            raise FDLInputError("cannot load the OpenCV face cascade", path)
        self.scale_factor = scale_factor
        self.min_neighbors = min_neighbors
        self.min_size = min_size
        self.detect_width = detect_width

    def prepare(self, frame):
        """The image this detector looks at (grey, at most ``detect_width`` wide) and its scale
        back to the frame: the part of :meth:`faces` a frame reader can do on its own thread."""
        cv2 = cv2_module()
        small, scale = _scaled(frame, self.detect_width)
        return (small if small.ndim == 2 else cv2.cvtColor(small, cv2.COLOR_BGR2GRAY)), scale

    def faces(self, frame, prepared=None) -> list[Face]:
        """Every face in a BGR or grey frame, in full-frame pixels (``prepared``: the frame's
        :meth:`prepare`, when it is already done)."""
        grey, scale = prepared or self.prepare(frame)
        boxes = self._cascade.detectMultiScale(grey, scaleFactor=self.scale_factor,
                                               minNeighbors=self.min_neighbors,
                                               minSize=(self.min_size, self.min_size))
        return [Face(x * scale, y * scale, w * scale, h * scale) for (x, y, w, h) in boxes]


class YunetDetector:
    """OpenCV's YuNet face detector (``cv2.FaceDetectorYN``). YuNet finds faces from about 10 px,
    so the default detect width of 320 keeps faces down to about 3-4 % of the frame width.
    ``score`` is the confidence a box needs (YuNet's own default is 0.9)."""

    name = "yunet"

    def __init__(self, score: float = 0.8, nms: float = 0.3, detect_width: int = 320,
                 model: str | os.PathLike = YUNET_MODEL):
        cv2 = cv2_module()
        if not hasattr(cv2, "FaceDetectorYN"):
            raise FDLInputError(f"this OpenCV ({cv2.__version__}) has no FaceDetectorYN: "
                                "use the haar detector or OpenCV 4.8 or newer")
        if not Path(model).is_file():
            raise FDLInputError("the YuNet face model is missing", model)
        self.score = score
        self.nms = nms
        self.detect_width = detect_width
        self._model = os.fspath(model)
        self._size: tuple[int, int] | None = None
        self._net = None

    def _detect(self, image):
        cv2 = cv2_module()
        size = (image.shape[1], image.shape[0])
        if self._net is not None:
            if self._size != size:
                self._net.setInputSize(size)
                self._size = size
            return self._net.detect(image)[1]
        # The first call builds the network. OpenCV 5 warns on stderr then that its new graph
        # engine ignores the (default) target: nothing to act on, so it is silenced.
        with opencv_quiet():
            try:
                self._net = cv2.FaceDetectorYN.create(self._model, "", size, self.score, self.nms, 5000)
                self._size = size
                return self._net.detect(image)[1]
            except cv2.error as exc:
                self._net = None
                raise FDLInputError(f"OpenCV cannot run the YuNet face model: {exc}", self._model) from exc

    def prepare(self, frame):
        """The image this detector looks at (BGR, at most ``detect_width`` wide) and its scale
        back to the frame: the part of :meth:`faces` a frame reader can do on its own thread."""
        cv2 = cv2_module()
        small, scale = _scaled(frame, self.detect_width)
        return (cv2.cvtColor(small, cv2.COLOR_GRAY2BGR) if small.ndim == 2 else small), scale

    def faces(self, frame, prepared=None) -> list[Face]:
        """Every face in a BGR (or grey) frame, in full-frame pixels (``prepared``: the frame's
        :meth:`prepare`, when it is already done)."""
        small, scale = prepared or self.prepare(frame)
        found = self._detect(small)
        if found is None:
            return []
        return [Face(float(x) * scale, float(y) * scale, float(w) * scale, float(h) * scale)
                for x, y, w, h in found[:, :4]]


def make_detector(name: str = DEFAULT_DETECTOR, **options) -> HaarDetector | YunetDetector:
    """The detector called ``name`` (one of :data:`DETECTORS`)."""
    if name == "yunet":
        return YunetDetector(**options)
    if name == "haar":
        return HaarDetector(**options)
    raise FDLInputError(f"unknown face detector {name!r} (known: {', '.join(DETECTORS)})")
