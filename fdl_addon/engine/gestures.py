"""The head storyboard: nods, shakes, tilts and turns as a Track on the head FAPs 48-50.

Each gesture starts and ends at rest and runs through waypoints joined by minimum-jerk strokes, so
it eases in and out like a real head movement:

- ``nod``: two or three down-and-back cycles within its frames (fewer when short); the down-stroke
  leads and is quicker than the return, and each cycle is smaller than the one before. DEGREES is
  the peak-to-peak swing of head pitch (FAP 48, + down).
- ``shake``: side-to-side cycles, first to the face's left, decaying; DEGREES peak to peak of head
  yaw (FAP 49, + the face's left).
- ``tilt``: roll (FAP 50, + toward the face's right) to DEGREES, held, and back.
- ``turn``: the head turns DEGREES toward a gaze direction, holds, and comes back.
- ``emphasis``: a quick nod of DEGREES whose lowest point lands on each stressed word of the
  speech (or of a viseme script) within its frames; the idle motion goes on between the nods.
  Stressed words are told by their vowels: a stressed vowel lasts longer than the unstressed ones
  around it, so the longest vowels, at least :data:`EMPHASIS_GAP` apart, carry the nods.
- ``still`` and ``idle``: no gesture; ``still`` also switches the idle Perlin motion off.

The Track's weight on the head FAPs says where the storyboard owns the head (1 in every entry but
``idle``, and around each emphasis nod; easing to 0 over :data:`IDLE_FADE` inside idle stretches
and after the storyboard): synchronisation suppresses the idle noise there and adds the gesture to
an eye behaviour's head.
"""

from __future__ import annotations

import numpy as np

from .eyes.motion import min_jerk
from .faps import AU_RADIANS, HEAD, columns
from .storyboard import DIRECTION_ANGLES, HeadEntry
from .track import Track

_HEAD = columns(HEAD)
AU_PER_DEGREE = np.pi / 180.0 / AU_RADIANS

#: Seconds per cycle that set how many cycles (1..3) a nod or shake makes in its frames [J]:
#: measured conversational nods run at about 1.5-3 Hz, shakes a little slower.
NOD_CYCLE = 0.6
SHAKE_CYCLE = 0.7
MAX_CYCLES = 3
#: Each cycle's share of the first one's amplitude: gestures die away [J].
DECAY = (1.0, 0.7, 0.5)
#: A nod's down-stroke takes this share of its cycle, the return the rest [J].
NOD_DOWN_SHARE = 0.4
#: Ease into and out of a tilt or turn, seconds (at most a third of the entry) [J].
HOLD_RAMP = 0.4
#: Idle motion fades back in (and out before a gesture) over this many seconds [J].
IDLE_FADE = 0.3
#: Emphasis nods: down-stroke and return (s), the lowest point this long after the vowel starts,
#: at least EMPHASIS_GAP apart, on vowels longer than EMPHASIS_SHARE of the vowels (the median) [J].
EMPHASIS_DOWN, EMPHASIS_UP, EMPHASIS_LAG = 0.15, 0.25, 0.05
EMPHASIS_GAP = 0.6
EMPHASIS_SHARE = 0.5
#: Viseme numbers of vowels (MPEG-4 visemes 10..14: a, e, i, o, u).
VOWEL_VISEMES = (10, 11, 12, 13, 14)


def _cycles(seconds: float, cycle: float) -> int:
    return int(np.clip(round(seconds / cycle), 1, MAX_CYCLES))


def waypoints(entry: HeadEntry, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Waypoints (m + 1, 3) of head (pitch, yaw, roll) in degrees and the m stroke durations (s)."""
    d = float(entry.degrees or 0.0)
    if entry.gesture == "nod":
        k = _cycles(seconds, NOD_CYCLE)
        points = [[0.0, 0.0, 0.0]]
        shares = []
        for a in DECAY[:k]:
            points += [[d * a, 0.0, 0.0], [0.0, 0.0, 0.0]]
            shares += [NOD_DOWN_SHARE, 1.0 - NOD_DOWN_SHARE]
        return np.array(points), np.array(shares) * seconds / k
    if entry.gesture == "shake":
        k = _cycles(seconds, SHAKE_CYCLE)
        extremes = [sign * d / 2.0 * a for a in DECAY[:k] for sign in (1.0, -1.0)]
        yaw = np.array([0.0, *extremes, 0.0])
        strokes = np.sqrt(np.abs(np.diff(yaw)))            # longer swings take longer, as in reaching
        points = np.zeros((len(yaw), 3))
        points[:, 1] = yaw
        return points, strokes / strokes.sum() * seconds
    if entry.gesture in ("tilt", "turn"):
        pose = np.zeros(3)
        if entry.gesture == "tilt":
            pose[2] = d if entry.direction == "right" else -d
        else:
            angle = np.radians(DIRECTION_ANGLES[entry.direction])
            pose[:2] = (-d * np.sin(angle), d * np.cos(angle))      # pitch + down, yaw + left
        ramp = min(HOLD_RAMP, seconds / 3.0)
        return np.array([np.zeros(3), pose, pose, np.zeros(3)]), np.array([ramp, seconds - 2 * ramp, ramp])
    return np.zeros((2, 3)), np.array([seconds])


def stroke_path(points: np.ndarray, durations: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Values (n, dim) at ``times`` (s from the start) along minimum-jerk strokes through ``points``."""
    ends = np.cumsum(durations)
    starts = ends - durations
    i = np.clip(np.searchsorted(ends, times, side="right"), 0, len(durations) - 1)
    r = (times - starts[i]) / np.maximum(durations[i], 1e-9)
    s = min_jerk(r)[:, None]
    return points[i] + s * (points[i + 1] - points[i])


def stressed_vowels(segments) -> np.ndarray:
    """Times (s) of the stressed vowels among viseme ``segments`` (objects with ``start``, ``end``
    and ``viseme``): the longest vowels, longest first chosen, at least :data:`EMPHASIS_GAP` apart."""
    vowels = [(s.end - s.start, s.start) for s in segments if s.viseme in VOWEL_VISEMES]
    if not vowels:
        return np.zeros(0)
    threshold = np.quantile([d for d, _ in vowels], EMPHASIS_SHARE)
    chosen: list[float] = []
    for duration, start in sorted(vowels, key=lambda v: (-v[0], v[1])):
        if duration >= threshold and all(abs(start - c) >= EMPHASIS_GAP for c in chosen):
            chosen.append(start)
    return np.array(sorted(chosen))


class HeadModule:
    """FapModule for a head storyboard (``headScript`` or an inline ``head = {...}``).

    ``segments`` (a callable giving the mouth's viseme segments, in seconds) places emphasis nods;
    without it ``emphasis`` entries make no nods."""

    def __init__(self, entries: list[HeadEntry], segments=None):
        self.entries = list(entries)
        self.segments = segments

    def n_frames(self, fps: float) -> int:
        return sum(e.frames for e in self.entries)

    def render(self, n_frames: int, fps: float, seed: int = 0) -> Track:
        track = Track.empty(n_frames)
        owned = np.zeros(n_frames, dtype=bool)
        start = 0
        for entry in self.entries:
            stop = min(start + entry.frames, n_frames)
            if stop > start and entry.gesture == "emphasis":
                self._emphasis(track.values, owned, entry, start, stop, fps)
            elif stop > start:
                times = np.arange(stop - start) / fps
                points, durations = waypoints(entry, entry.frames / fps)
                track.values[start:stop, _HEAD] = stroke_path(points, durations, times) * AU_PER_DEGREE
                owned[start:stop] = entry.gesture != "idle"
            start = stop
        track.weight[:, _HEAD] = ownership(owned, IDLE_FADE * fps)[:, None]
        return track

    def _emphasis(self, values, owned, entry: HeadEntry, start: int, stop: int, fps: float) -> None:
        """Quick nods on the stressed vowels between frames ``start`` and ``stop``."""
        accents = stressed_vowels(self.segments()) if self.segments is not None else np.zeros(0)
        points = np.array([[0.0, 0.0, 0.0], [entry.degrees, 0.0, 0.0], [0.0, 0.0, 0.0]])
        durations = np.array([EMPHASIS_DOWN, EMPHASIS_UP])
        for accent in accents:
            first = max(start, int(np.ceil((accent + EMPHASIS_LAG - EMPHASIS_DOWN) * fps)))
            last = min(stop, int(np.floor((accent + EMPHASIS_LAG + EMPHASIS_UP) * fps)) + 1)
            if last <= first:
                continue
            times = np.arange(first, last) / fps - (accent + EMPHASIS_LAG - EMPHASIS_DOWN)
            nod = stroke_path(points, durations, times)[:, 0] * AU_PER_DEGREE
            values[first:last, _HEAD[0]] = np.maximum(values[first:last, _HEAD[0]], nod)
            owned[first:last] = True


def ownership(owned: np.ndarray, fade_frames: float) -> np.ndarray:
    """1 on owned frames, easing to 0 over ``fade_frames`` on either side of them."""
    idx = np.flatnonzero(owned)
    if not len(idx):
        return np.zeros(len(owned))
    frames = np.arange(len(owned))
    j = np.clip(np.searchsorted(idx, frames), 1, len(idx) - 1) if len(idx) > 1 else np.zeros(len(owned), int)
    nearest = np.abs(frames - idx[j])
    if len(idx) > 1:
        nearest = np.minimum(nearest, np.abs(frames - idx[j - 1]))
    return 1.0 - min_jerk(nearest / max(fade_frames, 1e-9))
