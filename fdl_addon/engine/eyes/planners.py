"""Behaviour planners: what each eye behaviour does over time, event by event.

A planner starts at its entry's onset (``start``) and is then asked to plan every event before a
time (``plan_until``), so a behaviour can run for its frames or open-ended in chunks with the same
result. ``lookTo`` places the gaze with one saccade and holds it; ``pursuit`` moves it smoothly and
leaves it there; the statistical behaviours run the Eyes Alive state machine (mutual gaze <-> gaze
away) with their own parameters; ``ironic`` first rolls the eyes.
"""

from __future__ import annotations

import math

import numpy as np

from ..storyboard import DIRECTION_ANGLES, EyeEntry
from .behaviours import GazeParams
from .saccades import (
    FACE_SACCADE,
    MAG_SCALE,
    excursion_odds,
    saccade_duration,
    sample_direction,
    sample_magnitude,
)
from .timeline import Timeline, gaze_target

#: Smooth pursuit. [J] Mean speed 20 deg/s (peak 37.5 deg/s with the minimum-jerk profile), within
#: human pursuit's ~30-40 deg/s range; at least 0.2 s; latency 100 ms, shorter than a saccade's [S].
PURSUIT_SPEED = 20.0
PURSUIT_MIN = 0.2
PURSUIT_LATENCY = 0.1
#: [J] The head lags a pursuit by a further 0.1 s and takes 0.3 s longer.
PURSUIT_HEAD_LAG = 0.1
PURSUIT_HEAD_EXTRA = 0.3
#: Gaze within this distance of the primary position counts as mutual gaze at a behaviour's onset.
MUTUAL_RADIUS = 0.5


def entry_target(entry: EyeEntry) -> np.ndarray:
    """The absolute gaze target of a lookTo / pursuit entry, (yaw, pitch) degrees."""
    if entry.direction in (None, "center") or not entry.magnitude:
        return np.zeros(2)
    return gaze_target(DIRECTION_ANGLES[entry.direction], float(entry.magnitude))


class Planner:
    """Base: onset actions shared by every behaviour (aperture, blinks, head pose)."""

    def __init__(self, entry: EyeEntry, params: GazeParams, timeline: Timeline, rng: np.random.Generator,
                 t0: float, duration: float | None, previous: str | None = None):
        self.entry, self.p, self.tl, self.rng = entry, params, timeline, rng
        self.t0, self.duration = t0, duration
        self.previous = previous            # the behaviour before this one

    def start(self) -> None:
        p, tl, t = self.p, self.tl, self.t0
        tl.blinks.set_rate(t, p.blink_rate, p.blink_slowness)
        tl.set_aperture(t, p.lid_upper, p.lid_lower)
        self.side = 1.0 if self.rng.random() < 0.5 else -1.0
        if not p.head_follow:
            pitch, yaw, roll = p.head_pose
            if p.head_side_random:       # + roll tilts toward the face's right: the opposite side
                yaw, roll = yaw * self.side, -roll * self.side
            tl.head_pose(t, (pitch, yaw, roll))

    def plan_until(self, t_end: float) -> None:
        """Plan every event before ``t_end``; holding behaviours have none."""


class LookPlanner(Planner):
    """``lookTo``: one quick saccade to the target at the onset, then hold (no random saccades)."""

    def start(self) -> None:
        super().start()
        target = entry_target(self.entry)
        self.tl.saccade(self.t0, target, "look")
        if self.p.head_follow:
            self.tl.follow_head(self.t0, target)


class PursuitPlanner(Planner):
    """``pursuit``: a smooth move from wherever the eyes are to the absolute target, then hold.

    The target is the direction and magnitude measured from the primary position (as the paper's
    face-following case study computes them from the face's place in the image), so successive
    pursuits continue from where the previous one left the eyes and never return to the centre.
    A pursuit that follows a pursuit is already tracking: it starts at once, keeping the eyes' and
    head's velocity, so a stream of short entries (one per face detection) moves smoothly.
    """

    def start(self) -> None:
        super().start()
        tracking = self.previous == "pursuit"
        latency = 0.0 if tracking else PURSUIT_LATENCY
        tl, t = self.tl, self.t0 + latency
        target = entry_target(self.entry)
        dist = float(np.hypot(*(target - tl.gaze.value_at(t))))
        longest = max(PURSUIT_MIN, (self.duration or math.inf) - latency)
        dur = min(max(dist / PURSUIT_SPEED, PURSUIT_MIN), longest)
        tl.smooth(t, target, dur, "pursuit")
        if self.p.head_follow:
            lag = 0.0 if tracking else PURSUIT_LATENCY + PURSUIT_HEAD_LAG
            tl.follow_head(self.t0, target, latency=lag, extra=PURSUIT_HEAD_EXTRA)


class StatisticalPlanner(Planner):
    """The Eyes Alive model: mutual fixations and gaze-away excursions with the behaviour's laws.

    Gaze-away targets are drawn as a magnitude and one of eight directions measured from the primary
    position, [J] as SmartBody does: this keeps the gaze within the mode's range and makes every
    excursion end with a return toward the primary position. The interval drawn after a saccade is the
    fixation before the next one (mutual law after a return or face saccade, away law after an away).
    """

    def start(self) -> None:
        super().start()
        self._odds()
        self.state = "mutual"
        self._begin(self.t0)

    def _odds(self) -> None:
        # a state lasts its fixation plus the saccade into it (mean sizes 6.9 x scale and 1.25 degrees)
        p = self.p
        away = p.away_interval.expected() + saccade_duration(MAG_SCALE * p.magnitude_scale)
        mutual = p.mutual_interval.expected() + saccade_duration(sum(FACE_SACCADE) / 2)
        self.p_leave, self.p_return = excursion_odds(p.mutual_share, mutual, away)

    def _begin(self, t: float) -> None:
        """Enter mutual gaze at ``t``: return to primary if needed, then a mutual fixation.

        [J] If the eyes are already in mutual gaze the model is taken as running: the first fixation
        is a uniform share of one interval (listening mode would otherwise stare ~8 s at every onset).
        """
        interval = self.p.mutual_interval.sample(self.rng)
        gaze = self.tl.gaze
        if max(np.hypot(*gaze.value_at(t)), np.hypot(*gaze.target)) > MUTUAL_RADIUS:
            t += self.tl.saccade(t, (0.0, 0.0), "return", interval=interval)
        else:
            interval *= self.rng.random()
        self.state = "mutual"
        self.next = t + interval

    def _away(self, t: float) -> float:
        p = self.p
        direction = sample_direction(self.rng, p.direction_weights)
        magnitude = sample_magnitude(self.rng, p.magnitude_cap, p.magnitude_scale)
        interval = p.away_interval.sample(self.rng)
        dur = self.tl.saccade(t, gaze_target(direction, magnitude), "away", magnitude, direction, interval)
        self.state = "away"
        return dur + interval

    def _mutual(self, t: float, kind: str) -> float:
        if kind == "face":
            radius = self.rng.uniform(*FACE_SACCADE)
            target = gaze_target(self.rng.uniform(0.0, 360.0), radius)
        else:
            target = (0.0, 0.0)
        interval = self.p.mutual_interval.sample(self.rng)
        dur = self.tl.saccade(t, target, kind, interval=interval)
        self.state = "mutual"
        return dur + interval

    def plan_until(self, t_end: float) -> None:
        while self.next < t_end:
            t = self.next
            if self.state == "mutual":
                leave = self.rng.random() < self.p_leave
                self.next = t + (self._away(t) if leave else self._mutual(t, "face"))
            else:
                back = self.rng.random() < self.p_return
                self.next = t + (self._mutual(t, "return") if back else self._away(t))


class IronicPlanner(StatisticalPlanner):
    """``ironic``: an eye roll (up, an arc sideways, back) at the onset, then the statistics.

    [J] The roll lasts 90 % of the entry, between 0.8 and 2 s: a saccade up at 5 %, an arc of 60
    degrees toward the side at 25-65 %, a return saccade at 80 %.
    """

    def start(self) -> None:
        Planner.start(self)
        p, tl, t0 = self.p, self.tl, self.t0
        self._odds()
        span = min(max(0.9 * (self.duration or 2.0), 0.8), 2.0)
        m = p.roll_magnitude
        tl.saccade(t0 + 0.05 * span, gaze_target(90.0, m), "roll")
        tl.smooth(t0 + 0.25 * span, gaze_target(90.0 - 60.0 * self.side, m), 0.4 * span, "roll", arc=True)
        self._begin(t0 + 0.8 * span)


PLANNERS = {"lookTo": LookPlanner, "pursuit": PursuitPlanner, "ironic": IronicPlanner}


def make_planner(entry: EyeEntry, params: GazeParams, timeline: Timeline, rng: np.random.Generator,
                 t0: float, duration: float | None, previous: Planner | None = None) -> Planner:
    cls = PLANNERS.get(entry.behaviour)
    if cls is None:
        cls = StatisticalPlanner if entry.behaviour != "rest" else LookPlanner
    return cls(entry, params, timeline, rng, t0, duration, previous.entry.behaviour if previous else None)
