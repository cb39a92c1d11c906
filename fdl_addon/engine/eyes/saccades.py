"""The Eyes Alive saccade statistics (Lee, Badler & Badler 2002): magnitude, direction, duration, intervals.

Everything here is in seconds and degrees of visual angle, never in frames: the paper gives its
intervals in frames at 30 fps, which are converted once below, so the model runs the same at any scene
frame rate (the SmartBody implementation divides by its own time step instead and halves every
interval at 60 fps; see ``shared/reference/gaze-expression-coarticulation-models.md`` §1.5).

Direction angles follow :data:`fdl_addon.engine.storyboard.DIRECTION_ANGLES`: 0 = the face's own left,
90 = up, 180 = the face's own right, 270 = down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Frame rate of the paper's interval figures.
PAPER_FPS = 30.0

# --- magnitude: A = -6.9 ln(P / 15.7), P uniform on (0, 15] (percent chance of occurrence) [V]
MAG_SCALE = 6.9           # degrees; the exponential's scale
MAG_P_REF = 15.7
MAG_P_MAX = 15.0          # P <= 15 % gives the smallest saccade, 6.9 ln(15.7/15) = 0.31 degrees
#: Largest gaze-away magnitude per mode [S]. [J] One cap for every direction, as the paper gives one
#: per mode; SmartBody's smaller vertical/diagonal caps (x 0.5, x 0.75) are its own addition.
MAG_CAP = {"talking": 27.5, "listening": 22.7}

# --- direction: the eight bins of the paper's Table 1 (percent) [V via SmartBody attributes]
BIN_ANGLES = (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0)
#: [J] The table's 0 degrees is "right" as seen in the eye-tracker image, which is the subject's own
#: left; we put it at DIRECTION_ANGLES 0 (the face's own left). The table is nearly left/right
#: symmetric (15.54 vs 16.80 %), so the other reading would change little.
DIRECTION_PERCENT = (15.54, 6.46, 17.69, 7.44, 16.80, 7.89, 20.38, 7.79)

# --- duration: D = D0 + d * A [S]; SmartBody uses the same figures [V]
D0 = 0.025                # seconds
D_SLOPE = 0.0024          # seconds per degree

#: Shortest inter-saccadic interval. [J] 100 ms: the middle of the paper's 50-100 ms and below
#: Ruhland's ~150 ms, so that the away intervals of listening mode (13 +- 7 f) are barely clipped.
MIN_INTERVAL = 0.1

#: Share of time in mutual gaze per mode (Argyle & Cook, via the paper) [V].
MUTUAL_SHARE = {"talking": 0.41, "listening": 0.75}

#: Radius of the small saccades between points of the partner's face while in mutual gaze, degrees.
#: [J] 0.5-2 degrees: the eyes-mouth triangle of a face at conversational distance is about 4 degrees.
FACE_SACCADE = (0.5, 2.0)


@dataclass(frozen=True)
class IntervalLaw:
    """The distribution of the fixation time between two saccades: ``mean`` +- ``sd`` seconds.

    [J] Sampled as ``MIN_INTERVAL`` plus a gamma variate, which keeps the paper's mean and standard
    deviation exactly and never goes below the minimum. The reference suggests clipped Gaussians, but
    a Gaussian of 27.8 +- 24.0 f puts 12 % of its mass below zero, and redrawing those raises the mean
    by a quarter; the gamma needs no clipping. With the paper's figures its shape is 0.92 for
    talking/mutual (close to the exponential that 93.9 ~ 94.9 f suggests), 1.2 and 2.5 for the away
    states and 25 for listening/mutual (close to a Gaussian).
    """

    mean: float
    sd: float

    @property
    def shape(self) -> float:
        return ((self.mean - MIN_INTERVAL) / self.sd) ** 2

    @property
    def scale(self) -> float:
        return self.sd * self.sd / (self.mean - MIN_INTERVAL)

    def scaled(self, factor: float) -> IntervalLaw:
        """The same law with every interval ``factor`` times as long (never below the minimum)."""
        return IntervalLaw(max(self.mean * factor, MIN_INTERVAL + 0.01), self.sd * factor)

    def sample(self, rng: np.random.Generator) -> float:
        return MIN_INTERVAL + float(rng.gamma(self.shape, self.scale))

    def expected(self) -> float:
        return self.mean


#: Inter-saccadic intervals per mode and gaze state, mean and sd [S]; 30 fps frames -> seconds.
#: The spreads are read as standard deviations (SmartBody's ``X * sqrt(variant)`` would shrink
#: 94.9 f to 9.7 f).
INTERVALS = {
    ("talking", "mutual"): IntervalLaw(93.9 / PAPER_FPS, 94.9 / PAPER_FPS),
    ("talking", "away"): IntervalLaw(27.8 / PAPER_FPS, 24.0 / PAPER_FPS),
    ("listening", "mutual"): IntervalLaw(237.5 / PAPER_FPS, 47.1 / PAPER_FPS),
    ("listening", "away"): IntervalLaw(13.0 / PAPER_FPS, 7.1 / PAPER_FPS),
}


def sample_magnitude(rng: np.random.Generator, cap: float, scale: float = 1.0) -> float:
    """A gaze-away magnitude in degrees: the paper's law times ``scale``, truncated at ``cap``.

    ``cap`` applies after scaling. P is drawn on [P(cap), 15] instead of clipping the result, so the
    law is a truncated exponential without a pile-up at the cap.
    """
    base_cap = max(cap / scale, MAG_SCALE * math.log(MAG_P_REF / MAG_P_MAX) + 1e-6)
    p_low = MAG_P_REF * math.exp(-base_cap / MAG_SCALE)
    p = p_low + (MAG_P_MAX - p_low) * (1.0 - rng.random())      # (p_low, 15]
    return scale * -MAG_SCALE * math.log(p / MAG_P_REF)


def normalised(weights) -> tuple[float, ...]:
    weights = [float(w) for w in weights]
    total = sum(weights)
    return tuple(w / total for w in weights)


def sample_direction(rng: np.random.Generator, weights) -> float:
    """One of :data:`BIN_ANGLES` (degrees), drawn with the given normalised bin weights."""
    u = rng.random()
    acc = 0.0
    for angle, w in zip(BIN_ANGLES, weights, strict=True):
        acc += w
        if u < acc:
            return angle
    return BIN_ANGLES[-1]


def saccade_duration(amplitude: float) -> float:
    """D = D0 + d * A, seconds (10 degrees: 49 ms; 30 degrees: 97 ms)."""
    return D0 + D_SLOPE * abs(amplitude)


def saccade_progress(r: np.ndarray) -> np.ndarray:
    """Share of the saccade covered at time fraction ``r`` in [0, 1].

    [U -> J] The paper's 6th-order velocity polynomial (eq. 4) cannot be used as extracted, so the
    velocity is the skewed bell v ~ r (1 - r)^2: a quick acceleration and a longer deceleration, as in
    measured saccades. Its peak is 16/9 of the mean velocity, at a third of the duration: 20 degrees
    (73 ms) peak at ~490 deg/s, 30 degrees at ~550 deg/s, inside the 400-600 deg/s of large saccades.
    """
    r = np.clip(r, 0.0, 1.0)
    return r * r * (6.0 - 8.0 * r + 3.0 * r * r)


def excursion_odds(mutual_share: float, mutual_mean: float, away_mean: float) -> tuple[float, float]:
    """Probabilities that honour a share of time in mutual gaze, as (p_leave, p_return).

    Gaze alternates between mutual fixations and gaze-away fixations, each lasting an interval of its
    state's law. After a mutual fixation the eyes leave (a gaze-away saccade) with ``p_leave``, else
    make a small saccade within the partner's face; after an away fixation they return to the primary
    position with ``p_return``, else go to another away target. With x = Tm (1 - p) / (p Ta) the share
    is p when p_leave = min(1, x) and p_return = 1 / max(1, x). [J] This keeps both interval laws
    exactly as the paper gives them for any share, which the paper's fixed-share model cannot.
    """
    p = min(max(mutual_share, 0.0), 1.0)
    if p >= 1.0:
        return 0.0, 1.0
    if p <= 0.0:
        return 1.0, 0.0
    x = mutual_mean * (1.0 - p) / (p * away_mean)
    return min(1.0, x), 1.0 / max(1.0, x)
