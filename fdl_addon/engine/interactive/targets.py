"""Which face the eyes follow: faces tracked across frames, smoothed, and one chosen as the target.

A detector reports boxes frame by frame; some are false (a poster, a lamp) for a frame or two,
several people may be in view, and a real face is missed now and then. :class:`TargetTracker`
turns those boxes into one steady target:

- **tracks**: each box is matched to the track whose face is nearest to where the track's last
  detection and velocity put it now (within ``MATCH_DISTANCE`` face sizes, and of a similar size);
  boxes left over start new tracks, and a track that finds no box for ``keep_missing`` seconds ends;
- **persistence**: a track becomes a face the eyes may follow only after ``confirm_frames``
  consecutive detections, so a false detection of one or two frames never moves the eyes;
- **smoothing**: the centre and size of each track pass through a one-euro filter
  (:class:`OneEuroFilter`: little jitter at rest, little lag when the face moves fast);
- **the target policy** for several people: ``largest`` (the biggest box), ``nearest`` (the
  tallest face: the closest to the camera, measured by the face height, which a turned head keeps),
  or ``central`` (nearest to the image centre). The current target is kept until another face is
  clearly better (``SWITCH_MARGIN``) for ``switch_after`` seconds, or until it is lost: unseen for
  ``hand_over`` seconds while another confirmed face is in view, or for ``keep_missing`` seconds.

:meth:`TargetTracker.update` returns the target's smoothed box when the target was seen in that
frame, otherwise None (the gaze policy then holds and, after a while, hands back to the default
gaze). Plain arithmetic: no OpenCV here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .gaze import Face

#: Target policies, the first being the default.
TARGET_POLICIES = ("largest", "nearest", "central")

#: A box continues a track when its centre is within this many face sizes of the track's.
MATCH_DISTANCE = 0.8
#: ... and its size is within this factor of the track's.
MATCH_SIZE_RATIO = 1.8

#: How much better another face must be to take the target over: 25 % larger (``largest``,
#: ``nearest``: in log size) or 0.1 normalised image units closer to the centre (``central``).
SWITCH_MARGIN = {"largest": math.log(1.25), "nearest": math.log(1.25), "central": 0.1}


class OneEuroFilter:
    """The one-euro filter (Casiez, Roussel & Vogel, CHI 2012): a low-pass filter whose cut-off
    rises with the signal's speed. ``min_cutoff`` (Hz) sets the smoothing at rest, ``beta`` how
    fast the cut-off grows with speed (per unit of the value per second)."""

    def __init__(self, min_cutoff: float = 1.0, beta: float = 0.5, d_cutoff: float = 1.0):
        self.min_cutoff, self.beta, self.d_cutoff = min_cutoff, beta, d_cutoff
        self._value: float | None = None
        self._speed = 0.0
        self._time = 0.0

    @staticmethod
    def _alpha(cutoff: float, dt: float) -> float:
        tau = 1.0 / (2.0 * math.pi * cutoff)
        return 1.0 / (1.0 + tau / dt)

    def __call__(self, value: float, time: float) -> float:
        if self._value is None:
            self._value, self._time = value, time
            return value
        dt = time - self._time
        if dt <= 0:
            return self._value
        speed = (value - self._value) / dt
        self._speed += self._alpha(self.d_cutoff, dt) * (speed - self._speed)
        cutoff = self.min_cutoff + self.beta * abs(self._speed)
        self._value += self._alpha(cutoff, dt) * (value - self._value)
        self._time = time
        return self._value


@dataclass
class Track:
    """One face followed over frames, in normalised units of the frame width (centre, size)."""

    ident: int
    filters: tuple[OneEuroFilter, OneEuroFilter, OneEuroFilter, OneEuroFilter]
    cx: float
    cy: float
    w: float
    h: float
    last_seen: float
    raw: tuple[float, float] = (0.0, 0.0)           # the last detected centre (unsmoothed)
    velocity: tuple[float, float] = (0.0, 0.0)      # of the detected centre, per second
    streak: int = 1                     # consecutive detections
    confirmed: bool = False
    seen_now: bool = True               # matched in the latest frame

    @property
    def size(self) -> float:
        return max(self.w, self.h)

    def predicted(self, time: float) -> tuple[float, float]:
        """Where the face should be at ``time``: the last detection moved on at its velocity."""
        dt = min(time - self.last_seen, 0.2)
        return self.raw[0] + self.velocity[0] * dt, self.raw[1] + self.velocity[1] * dt

    def absorb(self, face: tuple[float, float, float, float], time: float) -> None:
        dt = time - self.last_seen
        if dt > 0:
            self.velocity = tuple(0.5 * v + 0.5 * (new - old) / dt
                                  for v, new, old in zip(self.velocity, face[:2], self.raw, strict=True))
        self.raw = face[:2]
        fx, fy, fw, fh = self.filters
        self.cx, self.cy = fx(face[0], time), fy(face[1], time)
        self.w, self.h = fw(face[2], time), fh(face[3], time)
        self.last_seen = time
        self.streak += 1
        self.seen_now = True

    def box(self, width: int) -> Face:
        """The smoothed box in pixels of a frame ``width`` pixels wide."""
        return Face((self.cx - self.w / 2) * width, (self.cy - self.h / 2) * width, self.w * width, self.h * width)


class TargetTracker:
    """Tracks the faces of successive frames and picks the one the eyes follow (see the module)."""

    def __init__(self, policy: str = TARGET_POLICIES[0], *, confirm_frames: int = 3, keep_missing: float = 0.5,
                 switch_after: float = 0.5, hand_over: float = 0.1, min_cutoff: float = 1.0, beta: float = 5.0):
        if policy not in TARGET_POLICIES:
            raise ValueError(f"unknown target policy {policy!r} (known: {', '.join(TARGET_POLICIES)})")
        self.policy = policy
        self.confirm_frames = confirm_frames
        self.keep_missing = keep_missing
        self.switch_after = switch_after
        self.hand_over = hand_over
        self.min_cutoff, self.beta = min_cutoff, beta
        self.tracks: list[Track] = []
        self.target: Track | None = None
        self._challenger: tuple[int, float] | None = None     # (track id, since when it is better)
        self._next_id = 0
        self._aspect = 1.0                                      # frame height / width

    # -- per frame ---------------------------------------------------------------------------------
    def expected(self, time: float, width: int) -> list[Face]:
        """Where the tracked faces should be at ``time``, in pixels of a frame ``width`` wide (for
        a detector that looks there only, between full scans)."""
        places = []
        for track in self.tracks:
            px, py = track.predicted(time)
            places.append(Face((px - track.w / 2) * width, (py - track.h / 2) * width,
                               track.w * width, track.h * width))
        return places

    def update(self, time: float, faces: list[Face], width: int, height: int) -> Face | None:
        """Take the faces detected in one frame (at ``time`` seconds); the target's smoothed box
        when the target was seen in this frame, else None."""
        self._aspect = height / width
        boxes = [((f.x + f.w / 2) / width, (f.y + f.h / 2) / width, f.w / width, f.h / width) for f in faces]
        self._match(boxes, time)
        self.tracks = [t for t in self.tracks if time - t.last_seen <= self.keep_missing]
        for track in self.tracks:
            if track.streak >= self.confirm_frames:
                track.confirmed = True
        self._choose(time)
        target = self.target
        return target.box(width) if target is not None and target.seen_now else None

    def _match(self, boxes: list[tuple[float, float, float, float]], time: float) -> None:
        pairs = []
        for ti, track in enumerate(self.tracks):
            track.seen_now = False
            px, py = track.predicted(time)
            for bi, (cx, cy, w, h) in enumerate(boxes):
                size = max(w, h)
                ratio = max(size, track.size) / max(1e-9, min(size, track.size))
                distance = math.hypot(cx - px, cy - py) / max(size, track.size)
                if distance <= MATCH_DISTANCE and ratio <= MATCH_SIZE_RATIO:
                    pairs.append((distance, ti, bi))
        used_tracks, used_boxes = set(), set()
        for _, ti, bi in sorted(pairs):
            if ti in used_tracks or bi in used_boxes:
                continue
            used_tracks.add(ti)
            used_boxes.add(bi)
            self.tracks[ti].absorb(boxes[bi], time)
        for track in self.tracks:
            if not track.seen_now:
                track.streak = 0
        for bi, box in enumerate(boxes):
            if bi not in used_boxes:
                self.tracks.append(self._new_track(box, time))

    def _new_track(self, box, time: float) -> Track:
        filters = tuple(OneEuroFilter(self.min_cutoff, self.beta) for _ in range(4))
        for f, v in zip(filters, box, strict=True):
            f(v, time)
        self._next_id += 1
        return Track(self._next_id, filters, *box, last_seen=time, raw=box[:2], confirmed=self.confirm_frames <= 1)

    # -- the target policy -------------------------------------------------------------------------
    def score(self, track: Track) -> float:
        """How much the policy wants ``track`` (higher is better); differences compare with
        :data:`SWITCH_MARGIN`."""
        if self.policy == "largest":
            return 0.5 * math.log(max(1e-9, track.w * track.h))
        if self.policy == "nearest":
            return math.log(max(1e-9, track.h))
        return -math.hypot(2.0 * track.cx - 1.0, (2.0 * track.cy - self._aspect) / self._aspect)

    def _choose(self, time: float) -> None:
        candidates = [t for t in self.tracks if t.confirmed]
        if self.target is not None and (self.target not in self.tracks or (
                time - self.target.last_seen >= self.hand_over and any(t.seen_now for t in candidates))):
            self.target = None                  # gone, or someone else is in view while it is unseen
        if not candidates:
            self._challenger = None
            return
        if self.target is None:
            candidates = [t for t in candidates if t.seen_now] or candidates
        best = max(candidates, key=self.score)
        if self.target is None:
            self.target, self._challenger = best, None
            return
        if best is self.target or self.score(best) - self.score(self.target) < SWITCH_MARGIN[self.policy]:
            self._challenger = None
            return
        if self._challenger is None or self._challenger[0] != best.ident:
            self._challenger = (best.ident, time)
        elif time - self._challenger[1] >= self.switch_after:
            self.target, self._challenger = best, None
