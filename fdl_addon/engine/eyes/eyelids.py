"""Eyelids: lids that follow vertical gaze, behaviour apertures, and blinks (timing and shape).

Lid offsets are in IRISD units (IRISD0 / 1024, IRISD0 being the neutral upper-to-lower lid distance):
+ on FAPs 19/20 lowers the upper lid, + on 21/22 raises the lower lid. Blinks are not baked into the
lid FAPs: they go to ``Track.blink`` (0 open .. 1 shut), which synchronisation applies after blending
the eye and expression lids.
"""

from __future__ import annotations

import bisect
import math
from collections import deque

import numpy as np

#: Lid travel per radian of eye pitch, IRISD units. [J] The lid margin rides on a globe of ~12 mm
#: radius at ~25 degrees above the axis, ~11 mm/rad, and IRISD0 is ~11 mm: about one IRISD0 per radian
#: (15 degrees down lowers the upper lid by a quarter of the aperture).
LID_UNITS_PER_RAD = 1024.0
#: Gains [J, after Becker & Fuchs [S]]: the upper lid follows downgaze fully and upgaze at 0.8;
#: the lower lid follows both at 0.3.
UPPER_GAIN_DOWN = 1.0
UPPER_GAIN_UP = 0.8
LOWER_GAIN = 0.3
#: One whole aperture in IRISD units (behaviour narrowing is given as a share of it).
APERTURE = 1024.0

#: Blink rates, per minute [V]: 17 at rest, 26 in conversation.
BLINK_RATE = {"listening": 17.0, "talking": 26.0}
#: Blink shape [S, Trutoiu et al.]: ~90 ms down, then [J] 20 ms shut, ~240 ms up (slow, asymptotic).
BLINK_CLOSE = 0.09
BLINK_HOLD = 0.02
BLINK_OPEN = 0.24
#: No blink starts within this time of the previous one [J] (a blink lasts 0.35 s; slowed blinks
#: keep 50 ms between the end of one and the start of the next).
BLINK_REFRACTORY = 0.4
#: Spread of the log-normal inter-blink intervals [V: log-normal], [J] sigma of ln = 0.6.
BLINK_LOG_SIGMA = 0.6
#: Gaze-evoked blinks [S, Evinger]: lid activity accompanies 97 % of shifts over 33 degrees.
#: [J] Probability ramps linearly from 0 at 10 degrees to 0.97 at 33 degrees.
EVOKED_FROM, EVOKED_FULL, EVOKED_MAX = 10.0, 33.0, 0.97


def lid_follow(eye_pitch_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(upper, lower) lid offsets for eye-in-head pitch in degrees (+ down)."""
    s = np.sin(np.radians(eye_pitch_deg)) * LID_UNITS_PER_RAD
    upper = np.where(s > 0.0, UPPER_GAIN_DOWN * s, UPPER_GAIN_UP * s)
    lower = -LOWER_GAIN * s
    return upper, lower


def evoked_probability(amplitude: float) -> float:
    """Chance that a gaze shift of ``amplitude`` degrees comes with a blink."""
    x = (abs(amplitude) - EVOKED_FROM) / (EVOKED_FULL - EVOKED_FROM)
    return EVOKED_MAX * min(max(x, 0.0), 1.0)


class BlinkScheduler:
    """Spontaneous blinks (log-normal intervals at a behaviour's rate) and gaze-evoked ones.

    Planned in time order with its own random stream, so generating in chunks gives the same blinks
    as generating at once. [J] An evoked blink takes the place of the next spontaneous one (the one
    after is drawn from where that would have been), so blinks cluster at gaze shifts while the rate
    stays the behaviour's.
    """

    def __init__(self, rng: np.random.Generator, rate: float, record: bool = False):
        self._rng = rng
        #: every blink onset so far when recording (``onsets`` forgets the old ones while streaming)
        self.history: list[float] | None = [] if record else None
        self._rate = rate
        self._slow = 1.0
        self._onset: list[float] = []
        self._slowness: list[float] = []
        self._pending: deque[tuple[float, float]] = deque()     # (time, amplitude) gaze shifts
        self._last = -math.inf
        # [J] the first blink comes after a uniform share of one interval, not a whole one
        self._next = self._rng.random() * self._interval()

    def _interval(self) -> float:
        mean = max(60.0 / self._rate - BLINK_REFRACTORY, 0.05)
        mu = math.log(mean) - 0.5 * BLINK_LOG_SIGMA ** 2
        return BLINK_REFRACTORY + float(self._rng.lognormal(mu, BLINK_LOG_SIGMA))

    def set_rate(self, t: float, rate: float, slowness: float = 1.0) -> None:
        """From ``t`` blink at ``rate`` per minute, each blink ``slowness`` times as long."""
        if self._next > t:
            self._next = t + (self._next - t) * self._rate / rate
        self._rate, self._slow = rate, slowness

    def gaze_shift(self, t: float, amplitude: float) -> None:
        """A saccade of ``amplitude`` degrees starts at ``t`` (a candidate for an evoked blink)."""
        self._pending.append((t, amplitude))

    def cut(self, t: float) -> None:
        """Forget gaze shifts planned at or after ``t``."""
        while self._pending and self._pending[-1][0] >= t:
            self._pending.pop()

    def _refractory(self) -> float:
        last = self._slowness[-1] if self._slowness else 1.0       # the last blink must be over
        return max(BLINK_REFRACTORY, (BLINK_CLOSE + BLINK_HOLD + BLINK_OPEN) * last + 0.05)

    def _blink(self, t: float) -> None:
        self._onset.append(t)
        self._slowness.append(self._slow)
        if self.history is not None:
            self.history.append(t)
        self._last = t

    def plan_until(self, t_end: float) -> None:
        """Decide every blink starting before ``t_end`` (gaze shifts before it must be known)."""
        while True:
            shift = self._pending[0] if self._pending else (math.inf, 0.0)
            if min(shift[0], self._next) >= t_end:
                return
            if shift[0] <= self._next:
                self._pending.popleft()
                evoked = self._rng.random() < evoked_probability(shift[1])
                if evoked and shift[0] - self._last >= self._refractory():
                    self._blink(shift[0])
                    self._next = max(self._next, shift[0]) + self._interval()
            else:
                t = max(self._next, self._last + self._refractory())
                self._blink(t)
                self._next = t + self._interval()

    @property
    def onsets(self) -> list[float]:
        return list(self._onset)

    def prune(self, t: float) -> None:
        longest = BLINK_CLOSE + BLINK_HOLD + BLINK_OPEN
        horizon = t - 2.0 * longest * max(self._slowness or [1.0])
        keep = max(bisect.bisect_right(self._onset, horizon) - 1, 0)
        del self._onset[:keep], self._slowness[:keep]

    def render(self, times: np.ndarray) -> np.ndarray:
        """Closure 0..1 at the given times: eased close, short hold, slow asymptotic opening."""
        if not self._onset:
            return np.zeros(len(times))
        onset = np.asarray(self._onset)
        idx = np.searchsorted(onset, times, side="right") - 1
        valid = idx >= 0
        idx = np.maximum(idx, 0)
        slow = np.asarray(self._slowness)[idx]
        u = times - onset[idx]
        tc, th, to = BLINK_CLOSE * slow, BLINK_HOLD * slow, BLINK_OPEN * slow
        rc = np.clip(u / tc, 0.0, 1.0)
        closing = rc * rc * (3.0 - 2.0 * rc)
        ro = np.clip((u - tc - th) / to, 0.0, 1.0)
        opening = (1.0 - ro) ** 2
        c = np.where(u < tc, closing, np.where(u < tc + th, 1.0, opening))
        return np.where(valid & (u >= 0.0), c, 0.0)
