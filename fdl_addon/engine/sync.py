"""The FAP Synchronisation module: merges the modules' Tracks into one FAP stream.

The paper's three conflict rules, made continuous by the Tracks' weights:

1. Mouth (jaw, lips, tongue) driven by an expression and by speech:
   ``F = E (1 - 0.75 w) + V 0.75 w`` with ``w`` the speech weight; while speaking (``w = 1``) this is
   the paper's ``F = (E + 3V) / 4``, and in the pauses the expression's mouth comes back. Without an
   expression, ``F = V w``: speech fades in and out with its weight.
2. Eyelids driven by the eyes and an expression: 25 % eyes, 75 % expression. Blinks then close
   the lids from wherever they are (a blink must shut the eye whatever the blend says).
3. Head: where an eye behaviour moves the head its FAPs are kept; elsewhere Perlin noise gives
   subtle idle motion (on top of any head pose an expression holds), cross-faded by the weight.
   A head storyboard's gesture wins over the idle noise (its weight fades the noise out) and adds
   to the eye behaviour's head motion.
4. Eyes hold their target (the vestibulo-ocular reflex): where the eye module drives the eyes, the
   eye FAPs counter-rotate whatever head motion the eye module did not plan itself.

A FAP driven by a single module passes through unchanged; other FAPs driven by several modules
add up. Finally a Track's ``override`` pins FAPs to its own values (the lips at a p/b/m closure).
"""

from __future__ import annotations

import numpy as np

from .eyes.vor import counter_rotate, relative_rotation
from .faps import EYEBALLS, EYELIDS, HEAD, MOUTH, NUM_FAPS, columns
from .noise import head_motion
from .seeds import IDLE, module_seed
from .stream import FapStream
from .track import Track

VISEME_SHARE = 0.75     # (E + 3V) / 4
EYES_SHARE = 0.25       # eyelids: 25 % eyes, 75 % expression

#: Eyelid FAPs (IRISD units) at which the lids meet: the upper lid travels most of the way.
CLOSED_LIDS = {19: 870.0, 20: 870.0, 21: 154.0, 22: 154.0}

_MOUTH = columns(MOUTH)
_LIDS = columns(EYELIDS)
_HEAD = columns(HEAD)
_EYE_YAW = columns(EYEBALLS[:2])
_EYE_PITCH = columns(EYEBALLS[2:])


def _blend(a: np.ndarray, wa: np.ndarray, b: np.ndarray, wb: np.ndarray, share_b: float) -> np.ndarray:
    """``a (1 - s wb) + b s wb``: ``s`` is ``share_b`` where ``a`` drives fully and 1 where ``a`` does
    not drive at all, so a FAP driven by one source passes through and every weight ramp is smooth."""
    s = 1.0 - (1.0 - share_b) * np.clip(wa, 0.0, 1.0)
    return a * (1.0 - s * wb) + b * (s * wb)


def synchronise(n_frames: int, fps: float, *, expression: Track | None = None, mouth: Track | None = None,
                eyes: Track | None = None, head: Track | None = None, idle_head: bool = True, seed: int = 0,
                name: str = "fdl", viseme_share: float = VISEME_SHARE, start: int = 0) -> FapStream:
    """Merge the Tracks (each fitted to ``n_frames``) into the scene's FAP stream.

    ``head`` (a head storyboard's Track) drives FAPs 48-50 only. ``seed`` is the scene seed (the
    idle noise draws its own stream from it); ``viseme_share`` is the speech's share of the mouth
    while speaking; ``start`` is the first frame's number on the idle noise's timeline (a
    streaming engine synchronises chunk by chunk).
    """
    head = head.fitted(n_frames) if head is not None else None
    tracks = [t.fitted(n_frames) if t is not None else Track.empty(n_frames) for t in (expression, mouth, eyes)]
    e, v, y = tracks
    values = e.values + v.values + y.values          # FAPs no rule covers simply add up

    values[:, _MOUTH] = _blend(e.values[:, _MOUTH], e.weight[:, _MOUTH], v.values[:, _MOUTH],
                               v.weight[:, _MOUTH], viseme_share) + y.values[:, _MOUTH]

    # Eyelids: the eyes are "b" with a 25 % share; the expression keeps 75 %.
    lids = _blend(e.values[:, _LIDS], e.weight[:, _LIDS], y.values[:, _LIDS], y.weight[:, _LIDS], EYES_SHARE)
    lids += v.values[:, _LIDS]
    if y.blink is not None:
        closed = np.array([CLOSED_LIDS[n] for n in EYELIDS])
        lids += np.clip(y.blink, 0.0, 1.0)[:, None] * (closed - lids)
    values[:, _LIDS] = lids

    for t in tracks:                                  # hard constraints (lip closures) win
        if t.override is not None:
            w = np.clip(t.override, 0.0, 1.0)
            values += w * (t.values - values)

    base = e.values[:, _HEAD] + v.values[:, _HEAD]
    if idle_head:
        speaking = v.weight[:, _MOUTH].max(axis=1) if v.weight.size else None
        curves = head_motion(n_frames, fps, module_seed(seed, IDLE), activity=speaking, start=start)
        noise = np.stack([curves[n] for n in HEAD], axis=1)
        base = base + (noise if head is None else noise * (1.0 - np.clip(head.weight[:, _HEAD], 0.0, 1.0)))
    w = np.clip(y.weight[:, _HEAD], 0.0, 1.0)
    values[:, _HEAD] = base * (1.0 - w) + (y.values[:, _HEAD] + e.values[:, _HEAD]) * w
    if head is not None:                              # gestures add to the eye behaviour's head
        values[:, _HEAD] += head.values[:, _HEAD]
    _hold_gaze(values, y)

    used = np.any(np.abs(values) >= 0.5, axis=0)      # FAPs that are non-zero once rounded
    used[:2] = False
    mask = np.broadcast_to(used, (n_frames, NUM_FAPS)).copy()
    return FapStream(values * used, mask, fps, name)


def _hold_gaze(values: np.ndarray, eyes: Track) -> None:
    """Counter-rotate the eye FAPs in ``values`` for the head motion the eye Track did not plan."""
    driven = np.clip(eyes.weight[:, _EYE_YAW[0]], 0.0, 1.0)
    rows = np.flatnonzero(driven)
    if not len(rows):
        return
    planned, actual = eyes.values[rows][:, _HEAD], values[rows][:, _HEAD]
    moved = np.any(planned != actual, axis=1)
    rows, w = rows[moved], driven[rows[moved]]
    if not len(rows):
        return
    relative = relative_rotation(planned[moved], actual[moved])
    for yaw_col, pitch_col in zip(_EYE_YAW, _EYE_PITCH, strict=True):
        yaw0, pitch0 = eyes.values[rows, yaw_col], eyes.values[rows, pitch_col]
        yaw, pitch = counter_rotate(yaw0, pitch0, relative)
        values[rows, yaw_col] += w * (yaw - yaw0)
        values[rows, pitch_col] += w * (pitch - pitch0)
