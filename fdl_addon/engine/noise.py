"""Perlin gradient noise in one dimension, vectorised, for idle head motion.

Improved-noise style (Perlin 2002): a seeded permutation of 256 lattice gradients and the quintic
fade 6t^5 - 15t^4 + 10t^3, so the motion has continuous velocity and acceleration. Noise is zero
at lattice points, hence the non-integer frequencies used by :func:`head_motion`.
"""

from __future__ import annotations

import numpy as np

from .faps import AU_RADIANS


def _fade(t: np.ndarray) -> np.ndarray:
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def perlin1d(x: np.ndarray, seed: int = 0) -> np.ndarray:
    """Gradient noise at positions ``x``; values lie roughly in [-0.5, 0.5]."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation(256)
    gradients = rng.uniform(-1.0, 1.0, 256)
    x = np.asarray(x, dtype=np.float64)
    i0 = np.floor(x).astype(np.int64)
    f = x - i0
    g0 = gradients[perm[i0 & 255]]
    g1 = gradients[perm[(i0 + 1) & 255]]
    n0 = g0 * f
    n1 = g1 * (f - 1.0)
    return n0 + _fade(f) * (n1 - n0)


def fractal(x: np.ndarray, seed: int, octaves: int = 3) -> np.ndarray:
    """Sum of octaves with halving amplitude and doubling frequency, normalised to about [-1, 1]."""
    total = np.zeros_like(np.asarray(x, dtype=np.float64))
    amplitude, norm = 1.0, 0.0
    for k in range(octaves):
        total += amplitude * perlin1d(x * (2.0 ** k) + 17.31 * k, seed * 7919 + k)
        norm += amplitude
        amplitude *= 0.5
    return total * (2.0 / norm)


# Idle head sway [J]: base frequency ~0.3 Hz (measured quiet-standing sway is 0.34-0.39 Hz), three
# octaves; peak amplitudes yaw 2 deg, pitch 1.5 deg, roll 1 deg at rest, 1.5x while speaking.
IDLE_FREQUENCY_HZ = 0.29
IDLE_AMPLITUDE_DEG = {48: 1.5, 49: 2.0, 50: 1.0}       # head_pitch, head_yaw, head_roll


def head_motion(n_frames: int, fps: float, seed: int, activity: np.ndarray | None = None,
                start: int = 0) -> dict[int, np.ndarray]:
    """Idle head FAPs 48-50 in AU for frames ``start .. start + n_frames``: one independent noise
    curve per axis, continuous across calls (a stream may ask for it chunk by chunk).

    ``activity`` (0..1 per frame, e.g. speech) raises the amplitude up to 1.5x.
    """
    t = np.arange(start, start + n_frames, dtype=np.float64) / fps
    gain = 1.0 if activity is None else 1.0 + 0.5 * np.asarray(activity, dtype=np.float64)
    out = {}
    for axis, (fap_number, degrees) in enumerate(IDLE_AMPLITUDE_DEG.items()):
        x = t * IDLE_FREQUENCY_HZ * (1.0 + 0.13 * axis) + 3.7 * axis
        amplitude_au = np.radians(degrees) / AU_RADIANS
        out[fap_number] = amplitude_au * gain * np.clip(fractal(x, seed + 101 * axis), -1.0, 1.0)
    return out
