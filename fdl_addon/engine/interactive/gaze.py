"""From a detected face to a gaze action: the "Following Faces" rules of the paper's case study (§4).

1. The face centre is converted to [-1, 1] on both image axes (0 at the image centre).
2. Each axis is classified on its own: beyond the dead zone (|v| > 0.1) it contributes a side.
3. The two sides combine into one of the eight directions; inside the dead zone on both axes
   there is no direction and the eyes keep their gaze.
4. The magnitude is the distance from the image centre × 20°.

Orientation: frames are raw camera images by default and the character looks toward the person,
so a face in the left half of a raw image turns the eyes to the character's own left (FAPs 23/24
positive) and a face in the upper half turns them up. ``mirrored=True`` handles sources that are
already flipped left to right (a "selfie" preview).

:class:`GazePolicy` turns a sequence of observations into ``EyeEntry("pursuit", ...)`` actions,
holding the last gaze while the face is lost briefly; after that the eyes (and head) glide back to
the centre and hand over to the default behaviour.
No OpenCV here: this module is plain arithmetic and is shared by the tracker and the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..storyboard import EyeEntry

#: Half-width of the dead zone in normalised image units (10 % of a half image).
DEAD_ZONE = 0.1

#: Degrees of eye rotation per unit of normalised distance from the image centre.
DEGREES_PER_UNIT = 20.0

# (horizontal side, vertical side) -> direction; +1 = the character's own left / up.
_DIRECTION_OF_SIDES = {
    (1, 0): "left", (-1, 0): "right", (0, 1): "up", (0, -1): "down",
    (1, 1): "upleft", (-1, 1): "upright", (1, -1): "downleft", (-1, -1): "downright",
}


@dataclass(frozen=True)
class Face:
    """A detected face: its bounding box in pixels of the full frame."""

    x: float
    y: float
    w: float
    h: float

    @property
    def centre(self) -> tuple[float, float]:
        return self.x + self.w / 2.0, self.y + self.h / 2.0

    @property
    def radius(self) -> float:
        return max(self.w, self.h) / 2.0


@dataclass(frozen=True)
class Gaze:
    """Where a face puts the character's eyes. ``direction`` is None inside the dead zone."""

    x: float                  # normalised image x, -1 (left edge) .. 1 (right edge)
    y: float                  # normalised image y, -1 (top edge) .. 1 (bottom edge)
    direction: str | None
    magnitude: float          # degrees


def normalised_centre(face: Face, width: int, height: int) -> tuple[float, float]:
    """The face centre in [-1, 1] image coordinates (+x toward the image's right, +y down)."""
    cx, cy = face.centre
    return 2.0 * cx / width - 1.0, 2.0 * cy / height - 1.0


def _side(value: float) -> int:
    if value > DEAD_ZONE:
        return 1
    if value < -DEAD_ZONE:
        return -1
    return 0


def gaze_for(x: float, y: float, mirrored: bool = False) -> Gaze:
    """The gaze for a face at normalised image position (``x``, ``y``)."""
    # Face coordinates: +x is the character's own left, +y up. In a raw image the camera's left is
    # the image's left and the character faces the same way as the camera.
    face_x = x if mirrored else -x
    sides = (_side(face_x), _side(-y))
    direction = _DIRECTION_OF_SIDES.get(sides)
    magnitude = min(60.0, DEGREES_PER_UNIT * math.hypot(x, y))
    return Gaze(x, y, direction, magnitude)


def gaze_for_face(face: Face, width: int, height: int, mirrored: bool = False) -> Gaze:
    """:func:`gaze_for` of a face box in a ``width`` × ``height`` frame."""
    return gaze_for(*normalised_centre(face, width, height), mirrored=mirrored)


@dataclass(frozen=True)
class Observation:
    """What the tracker saw in one frame."""

    time: float                     # seconds on the source's clock (media time for a file)
    index: int                      # frame number in the source
    face: Face | None               # the target face seen in this frame (smoothed), or None
    gaze: Gaze | None               # its gaze, or None when no face was found
    arrival: float = 0.0            # time.perf_counter() when the frame was read
    person: int | None = None       # which tracked face the target is (None: not tracked)


class GazePolicy:
    """Observations in, eye actions out (§4 steps 1-4 plus what to do when the face goes away).

    A pursuit is emitted when the direction changes or the magnitude moves by ``min_change``
    degrees or more. Inside the dead zone nothing is emitted, so the eyes hold. When the target
    becomes another person (``Observation.person`` changes), the eyes jump to them with a
    ``lookTo`` saccade, as people do (a smooth pursuit follows a moving target; it does not cross
    the room to a new one); inside the dead zone that saccade goes to the centre. When no face has
    been seen for ``lost_after`` seconds, the hand-back: a pursuit to the centre over
    ``hand_back_frames`` (the eyes and a following head glide back instead of jumping), then the
    default model; the next face found starts pursuing again.
    """

    def __init__(self, head: bool = False, pursuit_frames: int = 10, lost_after: float = 1.0,
                 min_change: float = 1.0, default_mode: str = "listening", default_p: float = 0.75,
                 default_frames: int = 250, hand_back_frames: int = 20):
        self.head = head
        self.pursuit_frames = pursuit_frames
        self.lost_after = lost_after
        self.min_change = min_change
        self.hand_back = (EyeEntry("pursuit", hand_back_frames, direction="center", magnitude=0.0, head=head),
                          EyeEntry("default", default_frames, mode=default_mode, params=(default_p,)))
        self._last: tuple[str, float] | None = None    # last emitted (direction, magnitude)
        self._last_seen: float | None = None
        self._following = False
        self._person: int | None = None

    @property
    def following(self) -> bool:
        """True while the eyes are under pursuit control (not handed back to default)."""
        return self._following

    def update(self, obs: Observation) -> list[EyeEntry]:
        """The actions caused by one observation (none, one, or the two of the hand-back)."""
        if obs.gaze is None:
            lost_for = obs.time - self._last_seen if self._last_seen is not None else 0.0
            if self._following and lost_for >= self.lost_after:
                self._following = False
                self._last = self._person = None
                return list(self.hand_back)
            return []
        self._last_seen = obs.time
        gaze = obs.gaze
        magnitude = round(gaze.magnitude, 1)
        if obs.person is not None and obs.person != self._person:
            self._person = obs.person
            self._last = (gaze.direction, magnitude)
            self._following = True
            return [EyeEntry("lookTo", self.pursuit_frames, direction=gaze.direction or "center",
                             magnitude=magnitude if gaze.direction else 0.0, head=self.head)]
        if gaze.direction is None:
            return []
        if self._last is not None:
            direction, previous = self._last
            if direction == gaze.direction and abs(previous - magnitude) < self.min_change:
                return []
        self._last = (gaze.direction, magnitude)
        self._following = True
        return [EyeEntry("pursuit", self.pursuit_frames, direction=gaze.direction, magnitude=magnitude,
                         head=self.head)]
