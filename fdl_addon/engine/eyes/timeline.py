"""The eye module's plan: gaze, head and lid trajectories, head weight and blinks, with the actions
behaviours use to change them (a saccade, a smooth gaze move, a head follow, an aperture change).

Gaze angles are world angles in degrees relative to the primary (mutual-gaze) position, in the FAP
sign convention: (yaw + face's own left, pitch + down). The head is (pitch + down, yaw + left,
roll), as FAPs 48-50. Every action also writes an optional event log that tests read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .eyelids import BlinkScheduler
from .head import HEAD_LATENCY, HeadWeight, head_duration, head_pose_for_gaze
from .motion import ARC, SACCADE, SMOOTH, Trajectory
from .saccades import saccade_duration

#: Head pose changes of a behaviour (not following a shift) take at least this long [J].
POSE_DURATION = 0.6
#: Aperture changes between behaviours ramp over this long [J].
APERTURE_RAMP = 0.25


def gaze_target(direction_deg: float, magnitude: float) -> np.ndarray:
    """(yaw, pitch) degrees for a direction angle (0 = face's left, 90 = up) and a magnitude."""
    a = math.radians(direction_deg)
    return np.array([magnitude * math.cos(a), -magnitude * math.sin(a)])


@dataclass(frozen=True)
class GazeEvent:
    """One planned gaze move, for tests and diagnostics."""

    time: float
    kind: str              # away | return | face | look | pursuit | roll
    start: tuple[float, float]
    end: tuple[float, float]
    duration: float
    magnitude: float | None = None      # drawn gaze-away magnitude (degrees)
    direction: float | None = None      # drawn direction bin (degrees)
    interval: float | None = None       # fixation drawn to follow it (s)

    @property
    def amplitude(self) -> float:
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])


class Timeline:
    """Trajectories being planned; behaviours add to it, the generator renders it."""

    def __init__(self, blink_rng: np.random.Generator, blink_rate: float, record: bool = False):
        self.gaze = Trajectory((0.0, 0.0))
        self.head = Trajectory((0.0, 0.0, 0.0))
        self.aperture = Trajectory((0.0, 0.0))
        self.head_weight = HeadWeight()
        self.blinks = BlinkScheduler(blink_rng, blink_rate, record)
        self.events: list[GazeEvent] | None = [] if record else None

    def _log(self, event: GazeEvent) -> None:
        if self.events is not None:
            self.events.append(event)

    def saccade(self, t: float, target, kind: str, magnitude=None, direction=None, interval=None) -> float:
        """A saccade starting at ``t``; returns its duration."""
        target = np.asarray(target, dtype=np.float64)
        start = self.gaze.value_at(t)
        amplitude = float(np.hypot(*(target - start)))
        dur = saccade_duration(amplitude)
        self.gaze.add(t, dur, target, SACCADE)
        self.blinks.gaze_shift(t, amplitude)
        self._log(GazeEvent(t, kind, tuple(start), tuple(target), dur, magnitude, direction, interval))
        return dur

    def smooth(self, t: float, target, duration: float, kind: str, arc: bool = False) -> None:
        """A smooth (pursuit-like) gaze move, straight or as an arc around the primary position."""
        start = self.gaze.add(t, duration, target, ARC if arc else SMOOTH)
        self._log(GazeEvent(t, kind, tuple(start), tuple(np.asarray(target, dtype=float)), duration))

    def follow_head(self, t: float, gaze, latency: float = HEAD_LATENCY, extra: float = 0.0) -> None:
        """The head takes its share of a shift to ``gaze``, starting ``latency`` after ``t``."""
        pose = np.array(head_pose_for_gaze(*gaze))
        amp = float(np.linalg.norm(pose - self.head.value_at(t + latency)))
        self.head_weight.engage(t)
        self.head.add(t + latency, head_duration(amp) + extra, pose, SMOOTH)

    def head_pose(self, t: float, pose, latency: float = HEAD_LATENCY) -> None:
        """Set the behaviour's head pose; a zero pose returns the head to rest and releases it."""
        pose = np.asarray(pose, dtype=np.float64)
        now = self.head.value_at(t + latency)
        amp = float(np.linalg.norm(pose - now))
        if np.any(np.abs(pose) > 1e-9):
            self.head_weight.engage(t)
        if amp > 1e-6:
            dur = max(POSE_DURATION, head_duration(amp))
            self.head.add(t + latency, dur, pose, SMOOTH)
            end = t + latency + dur
        else:
            end = t
        if not np.any(np.abs(pose) > 1e-9):
            self.head_weight.release(end)

    def set_aperture(self, t: float, upper: float, lower: float) -> None:
        if np.any(np.abs(self.aperture.target - (upper, lower)) > 1e-9):
            self.aperture.add(t, APERTURE_RAMP, (upper, lower), SMOOTH)

    def cut(self, t: float) -> None:
        """Drop everything planned at or after ``t``: a new behaviour starts there."""
        for traj in (self.gaze, self.head, self.aperture):
            traj.cut(t)
        self.head_weight.cut(t)
        self.blinks.cut(t)
        if self.events is not None:
            while self.events and self.events[-1].time >= t:
                self.events.pop()

    def prune(self, t: float) -> None:
        for traj in (self.gaze, self.head, self.aperture):
            traj.prune(t)
        self.head_weight.prune(t)
        self.blinks.prune(t)
