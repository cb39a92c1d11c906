"""A distance FAP carried by a rotation (open_jaw by the jaw bone, a closing lid by its rotation
about the eyeball): rotating by ``t`` about a unit axis through a pivot moves the feature point by
``weight * (A sin t + B (cos t - 1))`` along the FAP's direction, so the angle for any FAP value,
and the value of any angle, follow in closed form."""

from __future__ import annotations

import numpy as np


def terms(point, pivot, axis, direction, weight) -> tuple[float, float, float]:
    """Coefficients ``(A, B, weight)`` for ``point`` rotating about ``axis`` through ``pivot``."""
    v = np.asarray(point, float) - np.asarray(pivot, float)
    axis = np.asarray(axis, float)
    direction = np.asarray(direction, float)
    return float(direction @ np.cross(axis, v)), float(direction @ (v - (axis @ v) * axis)), float(weight)


def angle_for(displacement, jaw) -> tuple[np.ndarray, np.ndarray]:
    """Rotation angles giving ``displacement`` (model units), and a mask of the displacements
    beyond what the rotation can reach (those are clamped)."""
    a, b, w = jaw
    sign = 1.0 if a >= 0 else -1.0          # solve on the branch through angle 0
    a = abs(a)
    r = np.hypot(a, b)
    phi = np.arctan2(b, a)
    s = (np.asarray(displacement, float) / w + b) / r
    beyond = np.abs(s) > 1.0
    return sign * (np.arcsin(np.clip(s, -1.0, 1.0)) - phi), beyond


def displacement_for(angle, jaw) -> np.ndarray:
    a, b, w = jaw
    return w * (a * np.sin(angle) + b * (np.cos(angle) - 1.0))


def reach(jaw) -> tuple[float, float]:
    """The smallest and largest displacement the rotation can give the feature point."""
    a, b, w = jaw
    r = np.hypot(a, b)
    return w * (-r - b), w * (r - b)
