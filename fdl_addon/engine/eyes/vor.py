"""The vestibulo-ocular reflex: eyes that counter-rotate head motion to hold their target.

The eye module plans each frame's eye angles for the head it planned itself (eyes = gaze - head).
When the head actually does something else (a nod, a shake, a tilt, idle drift), the eyes turn so
that the line of sight stays where the eye module put it. Rotations compose as the Blender layer
bends the head and eye bones, ``R = Ry(yaw) Rx(pitch) Rz(roll)`` in MPEG-4 face axes (pitch + down,
yaw + the face's left, roll + toward its right), so a head roll swings an off-centre gaze around
the line of sight as it does on a rig.
"""

from __future__ import annotations

import numpy as np

from ..faps import AU_RADIANS

#: Eye-in-head angle the reflex may reach, degrees per axis (the comfortable oculomotor range; a
#: behaviour that already asks for more keeps what it asked) [J].
EYE_RANGE = 40.0


def head_matrix(head_au: np.ndarray) -> np.ndarray:
    """(n, 3, 3) head rotations ``Ry(yaw) Rx(pitch) Rz(roll)`` from FAPs 48-50 (pitch, yaw, roll)
    in AU, shape (n, 3), written out entry by entry."""
    pitch, yaw, roll = (np.asarray(head_au, float) * AU_RADIANS).T
    cp, sp, cy, sy, cr, sr = np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw), np.cos(roll), np.sin(roll)
    m = np.empty((len(pitch), 3, 3))
    m[:, 0, 0], m[:, 0, 1], m[:, 0, 2] = cy * cr + sy * sp * sr, sy * sp * cr - cy * sr, sy * cp
    m[:, 1, 0], m[:, 1, 1], m[:, 1, 2] = cp * sr, cp * cr, -sp
    m[:, 2, 0], m[:, 2, 1], m[:, 2, 2] = cy * sp * sr - sy * cr, sy * sr + cy * sp * cr, cy * cp
    return m


def relative_rotation(planned_head: np.ndarray, actual_head: np.ndarray) -> np.ndarray:
    """(n, 3, 3) ``R_actual^T R_planned``: takes a line of sight in the planned head's axes to the
    actual head's axes (both heads (n, 3) FAPs 48-50 in AU)."""
    return np.einsum("nji,njk->nik", head_matrix(actual_head), head_matrix(planned_head))


def sight_line(eye_yaw: np.ndarray, eye_pitch: np.ndarray) -> np.ndarray:
    """(n, 3) unit line of sight in head axes of an eye turned by yaw and pitch (AU)."""
    y, p = np.asarray(eye_yaw, float) * AU_RADIANS, np.asarray(eye_pitch, float) * AU_RADIANS
    return np.stack([np.cos(p) * np.sin(y), -np.sin(p), np.cos(p) * np.cos(y)], axis=1)


def counter_rotate(eye_yaw: np.ndarray, eye_pitch: np.ndarray, relative: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eye yaw and pitch (AU) that keep the gaze of ``eye_yaw``/``eye_pitch`` when the head moves by
    ``relative`` (from :func:`relative_rotation`), within :data:`EYE_RANGE`."""
    local = np.einsum("nij,nj->ni", relative, sight_line(eye_yaw, eye_pitch))
    yaw = np.arctan2(local[:, 0], local[:, 2]) / AU_RADIANS
    pitch = np.arcsin(np.clip(-local[:, 1], -1.0, 1.0)) / AU_RADIANS
    limit = np.radians(EYE_RANGE) / AU_RADIANS
    yaw_lim = np.maximum(limit, np.abs(eye_yaw))
    pitch_lim = np.maximum(limit, np.abs(eye_pitch))
    return np.clip(yaw, -yaw_lim, yaw_lim), np.clip(pitch, -pitch_lim, pitch_lim)
