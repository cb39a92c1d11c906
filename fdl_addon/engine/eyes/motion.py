"""Piecewise motion in continuous time, rendered for whole frame ranges at once.

A :class:`Trajectory` is a list of moves, each from the value the trajectory has when the move starts
to a target, over a duration, along a profile (a saccade's skewed bell, a smooth minimum-jerk curve or
an arc around the primary position). Planning adds moves one event at a time; rendering evaluates the
move active at every frame time with numpy, so no per-frame Python loop runs anywhere. Time is in
seconds, so the same plan renders at any frame rate.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from .saccades import saccade_progress

SACCADE, SMOOTH, ARC = 0, 1, 2


def min_jerk(r: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress 10r^3 - 15r^4 + 6r^5: zero velocity and acceleration at both ends."""
    r = np.clip(r, 0.0, 1.0)
    return r * r * r * (10.0 + r * (6.0 * r - 15.0))


def carry(r: np.ndarray) -> np.ndarray:
    """The quintic r - 6r^3 + 8r^4 - 3r^5: slope 1 at the start, and 0, flat, at the end.

    Added times (initial velocity x duration) to a smooth move, it lets a move that starts while
    another is still under way keep that velocity, so re-targeting never jerks.
    """
    r = np.clip(r, 0.0, 1.0)
    r2 = r * r
    return r - r2 * r * (6.0 - 8.0 * r + 3.0 * r2)


class Trajectory:
    """A vector value over time, built from moves added in time order."""

    def __init__(self, start):
        start = np.asarray(start, dtype=np.float64)
        self.dim = len(start)
        # a sentinel move that has "always" been at the start value
        self._t0 = [-math.inf]
        self._dur = [1.0]
        self._p0 = [start]
        self._p1 = [start]
        self._v0 = [np.zeros(self.dim)]
        self._kind = [SMOOTH]

    @property
    def _lists(self):
        return (self._t0, self._dur, self._p0, self._p1, self._v0, self._kind)

    @property
    def target(self) -> np.ndarray:
        """Where the last planned move ends."""
        return self._p1[-1].copy()

    def _eval(self, i: int, t: float, velocity: bool = False) -> np.ndarray:
        # scalar path in plain Python: planning calls this a few times per event
        p0, p1, v0 = self._p0[i], self._p1[i], self._v0[i]
        if not math.isfinite(self._t0[i]):
            return np.zeros(self.dim) if velocity else p1.copy()
        dur = self._dur[i]
        r = min(max((t - self._t0[i]) / dur, 0.0), 1.0)
        kind = self._kind[i]
        if velocity:
            if kind != SMOOTH or r >= 1.0:
                return np.zeros(self.dim)
            dm = 30.0 * r * r * (1.0 - r) ** 2
            dq = 1.0 - r * r * (18.0 - 32.0 * r + 15.0 * r * r)
            return (p1 - p0) * dm / dur + v0 * dq
        if kind == SACCADE:
            return p0 + r * r * (6.0 - 8.0 * r + 3.0 * r * r) * (p1 - p0)
        m = r * r * r * (10.0 + r * (6.0 * r - 15.0))
        if kind == ARC:
            return _arc(p0[None, :], p1[None, :], np.array([m]))[0]
        q = r - r * r * r * (6.0 - 8.0 * r + 3.0 * r * r)
        return p0 + m * (p1 - p0) + v0 * dur * q

    def value_at(self, t: float) -> np.ndarray:
        """The value at time ``t`` as planned so far."""
        return self._eval(bisect.bisect_right(self._t0, t) - 1, t)

    def velocity_at(self, t: float) -> np.ndarray:
        """Rate of change at ``t`` (units/s) of a smooth move; 0 during saccades, arcs and holds."""
        return self._eval(bisect.bisect_right(self._t0, t) - 1, t, velocity=True)

    def add(self, t0: float, duration: float, target, kind: int = SMOOTH) -> np.ndarray:
        """Move from the value at ``t0`` to ``target`` over ``duration`` s; returns the start value.

        A smooth move that starts while another smooth move is under way keeps its velocity.
        """
        if t0 < self._t0[-1]:
            raise ValueError("moves must be added in time order (cut the trajectory first)")
        start = self.value_at(t0)
        v0 = self.velocity_at(t0) if kind == SMOOTH else np.zeros(self.dim)
        end = np.asarray(target, dtype=np.float64).copy()
        values = (float(t0), max(float(duration), 1e-6), start, end, v0, kind)
        for lst, value in zip(self._lists, values, strict=True):
            lst.append(value)
        return start

    def cut(self, t: float) -> None:
        """Forget the moves planned to start at or after ``t`` (a new behaviour takes over there)."""
        keep = max(bisect.bisect_left(self._t0, t), 1)
        for lst in self._lists:
            del lst[keep:]

    def prune(self, t: float) -> None:
        """Drop the moves no time >= ``t`` can see any more (keeps streaming memory bounded)."""
        first = bisect.bisect_right(self._t0, t) - 1
        if first > 1:
            for lst in self._lists:
                del lst[1:first]

    def render(self, times: np.ndarray) -> np.ndarray:
        """Values at the given times, shape (n, dim)."""
        t0 = np.asarray(self._t0)
        idx = np.searchsorted(t0, times, side="right") - 1
        dur = np.asarray(self._dur)[idx]
        kind = np.asarray(self._kind)[idx]
        p0 = np.asarray(self._p0)[idx]
        p1 = np.asarray(self._p1)[idx]
        with np.errstate(invalid="ignore"):
            r = (times - t0[idx]) / dur
        r = np.where(np.isfinite(r), r, 1.0)
        s = np.where(kind == SACCADE, saccade_progress(r), min_jerk(r))
        out = p0 + s[:, None] * (p1 - p0)
        v0 = np.asarray(self._v0)[idx]
        if v0.any():
            out += v0 * (dur * carry(r))[:, None]
        arc = kind == ARC
        if arc.any():
            out[arc] = _arc(p0[arc], p1[arc], min_jerk(r[arc]))
        return out


def _arc(p0: np.ndarray, p1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at progress ``s`` along an arc around the origin from ``p0`` to ``p1`` (2-D)."""
    r0, r1 = np.hypot(p0[:, 0], p0[:, 1]), np.hypot(p1[:, 0], p1[:, 1])
    a0, a1 = np.arctan2(p0[:, 1], p0[:, 0]), np.arctan2(p1[:, 1], p1[:, 0])
    da = (a1 - a0 + np.pi) % (2.0 * np.pi) - np.pi
    a = a0 + s * da
    rad = r0 + s * (r1 - r0)
    return np.stack([rad * np.cos(a), rad * np.sin(a)], axis=1)


#: Fixational eye motion (drift and tremor) so that a held gaze is never dead still, per component:
#: (frequency Hz, amplitude degrees). [J] At most 0.16 degrees in all, far below 1 degree, at
#: incommensurate frequencies so that the pattern never visibly repeats.
JITTER = ((0.37, 0.08), (1.13, 0.05), (2.9, 0.03))


def jitter_phases(rng: np.random.Generator) -> np.ndarray:
    """Random phases for :func:`fixational_jitter`, one per component and axis."""
    return rng.uniform(0.0, 2.0 * np.pi, size=(len(JITTER), 2))


def fixational_jitter(times: np.ndarray, phases: np.ndarray) -> np.ndarray:
    """Small gaze offsets (n, 2) in degrees, a pure function of time (chunking does not change it)."""
    out = np.zeros((len(times), 2))
    for (freq, amp), ph in zip(JITTER, phases, strict=True):
        arg = 2.0 * np.pi * freq * times
        out[:, 0] += amp * np.sin(arg + ph[0])
        out[:, 1] += amp * np.sin(1.07 * arg + ph[1])
    return out
