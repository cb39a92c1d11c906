"""Feature points proposed from a head's own shape keys, and mirrored marking (numpy only).

A head with ARKit-style keys shows where its MPEG-4 feature points are by how the keys move it:
the chin (2.1) is the midline point ``jawOpen`` lowers most; the lower lip's inner edge (2.3) is the
highest midline point in front that follows the jaw, the upper lip's (2.2) the lowest one that stays;
the lip corners (8.3/8.4, 2.4/2.5) move most under ``mouthSmile``/``mouthStretch``; an upper lid
(3.1/3.2) moves most under its ``eyeBlink``, and the lower lid (3.3/3.4) is where it lands; the
pupil (3.5/3.6) lies between the lids; the brows (4.x) rise under ``browInnerUp``/``browOuterUp``;
the nose base (9.15) is the deepest midline point between the nose tip and the upper lip.

Everything works on face coordinates (+x the face's own left, +y up, +z toward the viewer).
:func:`from_keys` returns ``{feature point: (vertex indices, weights)}`` and the list of points it
could not place, with the reason.
"""

from __future__ import annotations

import numpy as np

#: Keys that show a side's motion, by what they show (canonical ARKit names; split halves count).
CORNER_KEYS = ("mouthSmile", "mouthStretch", "mouthDimple")
BLINK_KEY = "eyeBlink"
BROW_INNER, BROW_OUTER = "browInnerUp", "browOuterUp"


def _side_key(motion, base: str, side: str):
    return motion.get(base + ("Left" if side == "L" else "Right"))


def mirror_vertex(co: np.ndarray, index: int) -> int:
    """The vertex nearest the mirror image (x -> -x) of vertex ``index``."""
    target = co[index] * np.array([-1.0, 1.0, 1.0])
    return int(np.argmin(np.linalg.norm(co - target, axis=1)))


def _one(i) -> tuple[np.ndarray, np.ndarray]:
    return np.array([int(i)]), np.array([1.0])


def _profile(co, candidates, step: float) -> np.ndarray:
    """The front-most of ``candidates`` in each height band of ``step``: the silhouette seen from the
    side, without what lies inside the nostrils or the mouth."""
    if not len(candidates):
        return candidates
    bins = np.floor(co[candidates, 1] / step).astype(np.int64)
    order = np.lexsort((-co[candidates, 2], bins))
    first = np.concatenate([[True], bins[order][1:] != bins[order][:-1]])
    return candidates[order][first]


def from_keys(co: np.ndarray, motion: dict[str, np.ndarray]) -> tuple[dict, dict[str, str]]:
    """Feature points from key motion: ``({fp: (indices, weights)}, {fp: why it is missing})``.

    ``motion`` maps canonical ARKit names (``jawOpen``, ``eyeBlinkLeft``, ...) to per-vertex
    displacements with the key fully on."""
    co = np.asarray(co, float)
    width = float(np.ptp(co[:, 0]))
    points: dict[str, tuple] = {}
    missing: dict[str, str] = {}
    mid = np.abs(co[:, 0]) < 0.02 * width

    jaw = motion.get("jawOpen")
    if jaw is None:
        missing.update({p: "no jawOpen key to find the jaw and lips by" for p in ("2.1", "2.2", "2.3")})
    else:
        drop = -jaw[:, 1]
        # the chin is furthest from the jaw joint, so it travels furthest (the lip may drop further)
        chin = int(np.flatnonzero(mid)[np.argmax(np.linalg.norm(jaw[mid], axis=1))])
        points["2.1"] = _one(chin)
        full = drop[chin]
        follows, stays = mid & (drop > 0.6 * full), mid & (drop < 0.15 * full)
        front = co[:, 2] > co[chin, 2] - 0.25 * width
        lower = np.flatnonzero(follows & front & (co[:, 1] > co[chin, 1]))
        if len(lower):
            lip_b = int(lower[np.argmax(co[lower, 1])])
            upper = np.flatnonzero(stays & front & (co[:, 1] > co[lip_b, 1]))
            if len(upper):
                lip_t = int(upper[np.argmin(co[upper, 1])])
                points["2.3"], points["2.2"] = _one(lip_b), _one(lip_t)
                points["8.2"], points["8.1"] = _one(lip_b), _one(lip_t)
    for side, outer, inner in (("L", "8.3", "2.4"), ("R", "8.4", "2.5")):
        sign = 1.0 if side == "L" else -1.0
        moving = [m for base in CORNER_KEYS if (m := _side_key(motion, base, side)) is not None]
        if not moving:
            missing[outer] = missing[inner] = "no mouthSmile/mouthStretch key for this side"
            continue
        amount = sum(np.linalg.norm(m, axis=1) for m in moving)
        own = np.flatnonzero(co[:, 0] * sign > 0.05 * width)
        if "2.2" in points:                          # near the mouth's height
            y = co[points["2.2"][0][0], 1]
            own = own[np.abs(co[own, 1] - y) < 0.15 * width]
        corner = int(own[np.argmax(amount[own])])
        points[outer] = points[inner] = _one(corner)

    eye_points = {"L": ("3.1", "3.3", "3.5"), "R": ("3.2", "3.4", "3.6")}
    for side, (top, bottom, pupil) in eye_points.items():
        sign = 1.0 if side == "L" else -1.0
        blink = _side_key(motion, BLINK_KEY, side)
        if blink is None:
            missing[top] = missing[bottom] = missing[pupil] = "no eyeBlink key for this side"
            continue
        own = np.flatnonzero(co[:, 0] * sign > 0.05 * width)
        down = -blink[:, 1]
        lid = int(own[np.argmax(down[own])])
        shut = co[lid] + blink[lid]
        still = own[np.linalg.norm(blink[own], axis=1) < 0.3 * np.linalg.norm(blink[lid])]
        below = still[co[still, 1] < co[lid, 1]]
        low = int(below[np.argmin(np.linalg.norm(co[below] - shut, axis=1))])
        points[top], points[bottom] = _one(lid), _one(low)
        points[pupil] = (np.array([lid, low]), np.array([0.5, 0.5]))
        for base, fp in ((BROW_INNER, "4.1" if side == "L" else "4.2"),
                         (BROW_OUTER, "4.5" if side == "L" else "4.6")):
            key = _side_key(motion, base, side)
            if key is None and base in motion:
                key = motion[base] * (co[:, 0:1] * sign > 0)
            if key is not None:
                rise = key[:, 1]
                points[fp] = _one(own[np.argmax(rise[own])])

    if "2.2" in points and "3.1" in points:
        lip_t = points["2.2"][0][0]
        eye_y = co[points["3.1"][0][0], 1]
        band = np.flatnonzero(mid & (co[:, 1] > co[lip_t, 1]) & (co[:, 1] < eye_y))
        profile = _profile(co, band, 0.01 * width)
        if len(profile) > 4:
            tip = int(profile[np.argmax(co[profile, 2])])
            lip = profile[co[profile, 1] < 0.5 * (co[tip, 1] + co[lip_t, 1])]
            crest = int(lip[np.argmax(co[lip, 2])]) if len(lip) else lip_t   # the upper lip's front
            between = profile[(co[profile, 1] < co[tip, 1]) & (co[profile, 1] > co[crest, 1])]
            if len(between):                                 # the deepest point of the profile
                points["9.15"] = _one(between[np.argmin(co[between, 2])])
                points["9.3"] = _one(tip)
    for name in ("9.15",):
        if name not in points and name not in missing:
            missing[name] = "no upper lip and eyes to find the nose base between"
    return points, missing
