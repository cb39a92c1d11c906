"""Where the MPEG-4 feature points of a bundled head are: vertex indices per point (numpy only).

The head's own design (``heads.HeadSpec``) says where each point should be; this module picks the
mesh vertices there: lip contours from the lip material and the mouth line, eye points on the lid
margins and corners, the pupil at the eyeball's front pole, and so on. The build script stores
the result as ``FP_<g>.<i>`` vertex groups.
"""

from __future__ import annotations

import heads
import numpy as np

SKIN, UPPER_TEETH, LOWER_TEETH, TONGUE, EYE_L, EYE_R = range(6)


def _nearest(v, mask, target):
    idx = np.flatnonzero(mask)
    return int(idx[np.argmin(np.linalg.norm(v[idx] - np.asarray(target), axis=1))])


def _extreme(v, mask, axis, largest=True):
    idx = np.flatnonzero(mask)
    values = v[idx, axis]
    return int(idx[np.argmax(values) if largest else np.argmin(values)])


def _front(v, mask, x, y, radius):
    """The front-most vertex (largest z) near the line of sight through (x, y)."""
    near = mask & (np.hypot(v[:, 0] - x, v[:, 1] - y) < radius)
    if not near.any():
        near = mask & (np.hypot(v[:, 0] - x, v[:, 1] - y) < 3 * radius)
    return _extreme(v, near, 2)


def _direction(yaw, pitch):
    return np.array([np.cos(pitch) * np.sin(yaw), np.sin(pitch), np.cos(pitch) * np.cos(yaw)])


def feature_points(s: heads.HeadSpec, v, faces, mats, part) -> dict[str, list[int]]:
    """``{"2.1": [vertex], ...}`` for every feature point the generator and the FAPU use."""
    g = s.grid
    skin = part == SKIN
    lips = np.zeros(len(v), bool)
    for f, m in zip(faces, mats, strict=True):
        if m == heads.MATERIALS.index("lips"):
            lips[list(f)] = True
    q = heads._lip_warp(v, s)
    out: dict[str, int] = {}
    ex, ey, ez = s.eye_c
    r0 = s.eye_r + s.gap
    # Chin and jaw.
    # 2.1, the bottom of the chin: the mid-line point furthest down and forward.
    chin = skin & (np.abs(v[:, 0]) < 0.6 * g) & (v[:, 2] > s.chin_c[2] - 0.5 * s.chin_r[2]) \
        & (v[:, 1] < s.chin_c[1]) & (v[:, 1] > s.chin_c[1] - 2 * s.chin_r[1])
    idx = np.flatnonzero(chin)
    out["2.1"] = int(idx[np.argmax(v[idx] @ np.array([0.0, -0.8, 0.6]))])
    out["2.10"] = _front(v, skin, 0.0, s.chin_c[1], g)
    # Inner lip contour: the lip margins on either side of the mouth line.
    margin = skin & (np.abs(v[:, 1] - s.mouth_y) < 0.5 * g) & (q[:, 2] > s.mouth_z - 2.0 * s.lip_d)
    upper, lower = margin & (v[:, 1] > s.mouth_y), margin & (v[:, 1] < s.mouth_y)
    half = 0.5 * s.mouth_w
    for name, sel, x in (("2.2", upper, 0.0), ("2.3", lower, 0.0), ("2.6", upper, half),
                         ("2.7", upper, -half), ("2.8", lower, half), ("2.9", lower, -half)):
        out[name] = _extreme(v, sel & (np.abs(v[:, 0] - x) < 0.6 * g), 2)
    for name, sign in (("2.4", 1.0), ("2.5", -1.0)):
        x = sign * 0.97 * s.mouth_w
        out[name] = _nearest(v, margin, (x, s.mouth_y, v[_front(v, skin, x, s.mouth_y, g), 2]))
    # Outer lip contour: the edges of the lip material.
    lip_front = lips & (q[:, 2] > s.mouth_z - 1.2 * s.lip_d)
    out["8.3"] = _extreme(v, lip_front & (v[:, 0] > 0), 0)
    out["8.4"] = _extreme(v, lip_front & (v[:, 0] < 0), 0, largest=False)
    mid = 0.5 * v[out["8.3"], 0]
    for name, x, top in (("8.1", 0.0, True), ("8.2", 0.0, False), ("8.5", mid, True), ("8.6", -mid, True),
                         ("8.7", mid, False), ("8.8", -mid, False)):
        side = (v[:, 1] > s.mouth_y) if top else (v[:, 1] < s.mouth_y)
        column = lip_front & (np.abs(v[:, 0] - x) < 0.6 * g) & side
        out[name] = _extreme(v, column, 1, largest=top)
    # Eyes: lid margins at the top and bottom of the opening, corners, pupils.
    up, low = heads.aperture_bounds(s, np.array([0.0]))
    for sign, names in ((1.0, ("3.1", "3.3", "3.7", "3.11")), (-1.0, ("3.2", "3.4", "3.8", "3.12"))):
        c = np.array([sign * ex, ey, ez])
        rad = r0 + 0.5 * s.lid_t
        out[names[0]] = _nearest(v, skin, c + rad * _direction(0.0, up[0]))
        out[names[1]] = _nearest(v, skin, c + rad * _direction(0.0, low[0]))
        out[names[2]] = _nearest(v, skin, c + rad * _direction(0.98 * s.aperture[0], 0.0))    # toward +x
        out[names[3]] = _nearest(v, skin, c + rad * _direction(-0.98 * s.aperture[0], 0.0))
    out["3.5"] = int(np.flatnonzero(part == EYE_L)[0])          # the eyeball's front pole
    out["3.6"] = int(np.flatnonzero(part == EYE_R)[0])
    # Brows.
    lb = s.brow[3]
    for dx, left, right in ((-1.0, "4.1", "4.2"), (0.0, "4.3", "4.4"), (1.0, "4.5", "4.6")):
        y = heads.brow_arch(s, dx)
        out[left] = _front(v, skin, ex + dx * lb, y, g)
        out[right] = _front(v, skin, -(ex + dx * lb), y, g)
    # Cheeks.
    for name, sign in (("5.1", 1.0), ("5.2", -1.0)):
        out[name] = _front(v, skin, sign * s.cheek_c[0], s.cheek_c[1], g)
    for name, sign in (("5.3", 1.0), ("5.4", -1.0)):
        out[name] = _front(v, skin, sign * (ex + 0.4 * s.eye_r), ey - s.eye_r - s.lid_t - 0.05, g)
    # Tongue.
    tongue = part == TONGUE
    out["6.1"] = _extreme(v, tongue, 2)
    _, tc, tr = heads.tongue_field(s)
    out["6.2"] = _extreme(v, tongue & (np.abs(v[:, 0]) < g) & (np.abs(v[:, 2] - tc[2]) < 0.3 * tr[2]), 1)
    # Nose.
    out["9.3"] = _extreme(v, skin & (np.abs(v[:, 0]) < 0.6 * g), 2)
    for name, sign in (("9.1", 1.0), ("9.2", -1.0)):
        out[name] = _nearest(v, skin, (sign * (s.wing_c[0] + s.wing_r), s.wing_c[1], s.wing_c[2]))
    # 9.15, where the nose meets the upper lip: the knee of the mid-line profile between the nose tip
    # and the top of the upper lip (the point furthest behind the chord joining them).
    mid_line = skin & (np.abs(v[:, 0]) < 0.6 * g) & (v[:, 2] > s.mouth_z - 3 * s.lip_d)
    tip, lip = v[out["9.3"]], v[out["8.1"]]
    profile = []
    for y in np.arange(lip[1], tip[1], 0.5 * g):
        row = mid_line & (np.abs(v[:, 1] - y) < 0.5 * g)
        if row.any():
            profile.append(_extreme(v, row, 2))
    chord = (tip - lip)[1:] / np.linalg.norm((tip - lip)[1:])
    normal = np.array([chord[1], -chord[0]])               # points behind the chord (toward -z)
    out["9.15"] = max(profile, key=lambda i: (v[i, 1:] - lip[1:]) @ normal)
    # Ears.
    for sign, (top, back, lobe) in ((1.0, ("10.1", "10.3", "10.5")), (-1.0, ("10.2", "10.4", "10.6"))):
        ear = skin & (v[:, 0] * sign > s.ear_c[0] - 0.3 * s.ear_r[0]) & \
            (np.abs(v[:, 1] - s.ear_c[1]) < 1.4 * s.ear_r[1]) & \
            (np.abs(v[:, 2] - s.ear_c[2]) < 1.4 * s.ear_r[2])
        out[top] = _extreme(v, ear, 1)
        out[back] = _extreme(v, ear, 2, largest=False)
        out[lobe] = _extreme(v, ear, 1, largest=False)
    return {k: [i] for k, i in out.items()}
