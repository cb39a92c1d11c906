"""Coarticulation: Cohen-Massaro dominance blending of viseme targets, with hard lip constraints.

Every segment s pulls each articulatory channel c towards its viseme target T_s with a dominance
D_sc(t) = a_sc * exp(-theta * |t - centre_s|), theta being the anticipation rate before the centre
and the carry-over rate after it; the channel follows sum(D T) / sum(D). Channels group the mouth
FAPs: jaw, lip opening, lip shape (spread/round/protrude, corners) and tongue. The rates and
strengths below are our judgement (time in seconds):

- vowels dominate everything (a = 1, theta = 30/s); "o"/"u" (and the lip-heavy "ch", "r") spread
  their lip shape far ahead (theta before = 8/s for o/u, 15/s for ch/r): anticipatory rounding
  shows about 150 ms before the vowel;
- p b m and f v dominate lip opening and jaw sharply (theta = 70/s); tongue-tip and velar
  consonants barely touch the lips (a = 0.35) and own the tongue;
- a short pause (< 100 ms) has almost no dominance, so the mouth holds its shape through it; a
  long one returns to rest;
- no shape for less than 70 ms: a shorter segment is widened to 70 ms at its neighbours' expense
  where they can spare it (as Rhubarb Lip Sync does), and where they cannot it loses dominance
  in proportion (p b m / f v are exempt: they are constrained instead).

Dominance blending alone lets a short /b/ between open vowels stay ajar (a known weakness), so
closure and contact are imposed afterwards: on the frames of each p b m (or the frame nearest its
centre) the lip channels take the "pbm" target exactly -- lips shut -- and for f v the "fv"
target, lower lip on the upper teeth; the correction fades over 50 ms either side.
"""

from __future__ import annotations

import numpy as np

from ..faps import MOUTH, NUM_FAPS, columns
from ..storyboard import VisemeEntry
from ..track import Track
from ..visemes import viseme_table
from .phonemes import BILABIAL, LABIODENTAL, Segment

JAW, LIPS, SHAPE, TONGUE = range(4)
_CHANNEL_FAPS = {
    JAW: (3, 14, 15, 18),
    LIPS: (4, 5, 8, 9, 10, 11, 51, 52, 55, 56, 57, 58),
    SHAPE: (6, 7, 12, 13, 16, 17, 53, 54, 59, 60),
    TONGUE: (43, 44, 45, 46, 47),
}
CHANNEL_COLUMNS = {c: columns(f) for c, f in _CHANNEL_FAPS.items()}
MOUTH_COLUMNS = columns(MOUTH)

# viseme -> (strength per channel (jaw, lips, shape, tongue), theta, shape theta before the centre)
_VOWEL = ((1.0, 1.0, 1.0, 0.6), 30.0, 30.0)
_ROUNDED = ((1.0, 1.0, 1.0, 0.6), 30.0, 8.0)
_TONGUE_ONLY = ((0.6, 0.35, 0.3, 1.0), 45.0, 45.0)
PARAMS = {
    0: ((0.6, 0.6, 0.6, 0.6), 10.0, 10.0),
    1: ((0.9, 1.0, 0.5, 0.1), 70.0, 70.0),
    2: ((0.9, 1.0, 0.5, 0.1), 70.0, 70.0),
    3: ((0.7, 0.5, 0.3, 1.0), 50.0, 50.0),
    4: _TONGUE_ONLY, 5: _TONGUE_ONLY, 8: _TONGUE_ONLY,
    6: ((0.7, 0.7, 1.0, 0.9), 40.0, 15.0),
    7: ((0.6, 0.5, 0.6, 1.0), 45.0, 45.0),
    9: ((0.6, 0.6, 0.9, 0.8), 40.0, 15.0),
    10: _VOWEL, 11: _VOWEL, 12: _VOWEL, 13: _ROUNDED, 14: _ROUNDED,
}
MIN_SHAPE = 0.07                 # seconds: shorter segments lose dominance in proportion
HOLD_PAUSE = 0.10                # pauses shorter than this hold the mouth
REST_PAUSE = 0.35                # pauses this long dominate fully (mouth at rest)
CONSTRAINT_FADE = 0.05           # seconds over which a closure/contact correction fades
SPEECH_PAUSE = 0.30              # speech weight stays 1 through pauses shorter than this
SPEECH_RAMP = 0.15               # and eases to 0 over this long in longer ones
_CUTOFF = 1e-4                   # dominance below this is ignored
_CONSTRAINED = {BILABIAL: (JAW, LIPS), LABIODENTAL: (JAW, LIPS)}


def _strength(seg: Segment) -> float:
    """Dominance scale of a segment: pauses by length, short phones by the anti-flicker rule."""
    if seg.viseme == 0:
        return float(np.clip((seg.duration - HOLD_PAUSE) / (REST_PAUSE - HOLD_PAUSE), 0.02, 1.0))
    scale = seg.strength
    if seg.viseme not in _CONSTRAINED and seg.duration < MIN_SHAPE:
        scale *= max(0.25, seg.duration / MIN_SHAPE)
    return scale


def held_long_enough(segments: list[Segment]) -> list[Segment]:
    """Segments shorter than MIN_SHAPE widened to it where their neighbours can spare the time
    (each neighbour keeps MIN_SHAPE; a pause may give all but MIN_SHAPE too); p b m / f v and
    pauses are not widened. This is the anti-flicker rule: no shape is shown for a single frame."""
    segs = list(segments)
    for i, seg in enumerate(segs):
        if seg.viseme == 0 or seg.viseme in _CONSTRAINED or seg.duration >= MIN_SHAPE:
            continue
        need = MIN_SHAPE - seg.duration
        spare = [max(0.0, segs[j].duration - MIN_SHAPE) if 0 <= j < len(segs) else 0.0
                 for j in (i - 1, i + 1)]
        left = min(need / 2, spare[0])
        right = min(need - left, spare[1])
        left = min(need - right, spare[0])
        start, end = seg.start - left, seg.end + right
        if left > 0:
            p = segs[i - 1]
            segs[i - 1] = Segment(p.start, start, p.viseme, p.phoneme, p.strength)
        if right > 0:
            q = segs[i + 1]
            segs[i + 1] = Segment(end, q.end, q.viseme, q.phoneme, q.strength)
        segs[i] = Segment(start, end, seg.viseme, seg.phoneme, seg.strength)
    return segs


def blend(segments: list[Segment], times: np.ndarray, table: np.ndarray) -> np.ndarray:
    """(len(times), 68) mouth FAP values: dominance blending, then closure/contact constraints."""
    n = len(times)
    values = np.zeros((n, NUM_FAPS))
    if not segments or n == 0:
        return values
    constrained = segments
    segments = held_long_enough(segments)
    num = {c: np.zeros((n, len(cols))) for c, cols in CHANNEL_COLUMNS.items()}
    den = {c: np.full(n, 1e-9) for c in CHANNEL_COLUMNS}      # a faint pull towards rest
    for seg in segments:
        alphas, theta, shape_before = PARAMS[seg.viseme]
        scale = _strength(seg)
        target = table[seg.viseme]
        for c, cols in CHANNEL_COLUMNS.items():
            alpha = alphas[c] * scale
            before = shape_before if c == SHAPE else theta
            reach_before = np.log(alpha / _CUTOFF) / before if alpha > _CUTOFF else 0.0
            reach_after = np.log(alpha / _CUTOFF) / theta if alpha > _CUTOFF else 0.0
            lo = np.searchsorted(times, seg.centre - reach_before)
            hi = np.searchsorted(times, seg.centre + reach_after)
            if hi <= lo:
                continue
            tau = seg.centre - times[lo:hi]
            dom = alpha * np.exp(-np.where(tau >= 0, before, theta) * np.abs(tau))
            num[c][lo:hi] += dom[:, None] * target[cols][None, :]
            den[c][lo:hi] += dom
    for c, cols in CHANNEL_COLUMNS.items():
        values[:, cols] = num[c] / den[c][:, None]
    _constrain(values, constrained, times, table)
    return values


def _core_frames(seg: Segment, times: np.ndarray) -> np.ndarray:
    """Indices of the frames inside a segment, or the one nearest its centre if none is."""
    inside = np.flatnonzero((times >= seg.start) & (times < seg.end))
    return inside if len(inside) else np.array([int(np.argmin(np.abs(times - seg.centre)))])


def _constrain(values: np.ndarray, segments: list[Segment], times: np.ndarray, table: np.ndarray) -> None:
    """Impose lip closure (p b m) and lip-teeth contact (f v) on their frames, fading out around."""
    for seg in segments:
        if seg.viseme not in _CONSTRAINED:
            continue
        core = _core_frames(seg, times)
        t0, t1 = times[core[0]], times[core[-1]]
        dist = np.maximum(t0 - times, 0.0) + np.maximum(times - t1, 0.0)
        weight = np.where(dist < CONSTRAINT_FADE, 0.5 + 0.5 * np.cos(np.pi * dist / CONSTRAINT_FADE), 0.0)
        weight[core] = 1.0
        for c in _CONSTRAINED[seg.viseme]:
            cols = CHANNEL_COLUMNS[c]
            target = table[seg.viseme][cols]
            values[:, cols] += weight[:, None] * (target[None, :] - values[:, cols])


def speech_activity(segments: list[Segment], times: np.ndarray) -> np.ndarray:
    """Speech weight per frame: 1 while speaking and through short pauses, easing to 0 in long ones."""
    spans = [(s.start, s.end) for s in segments if s.viseme != 0]
    weight = np.zeros(len(times))
    if not spans:
        return weight
    merged: list[list[float]] = []
    for a, b in spans:
        if merged and a - merged[-1][1] < SPEECH_PAUSE:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    for a, b in merged:
        dist = np.maximum(a - times, 0.0) + np.maximum(times - b, 0.0)
        x = np.clip(1.0 - dist / SPEECH_RAMP, 0.0, 1.0)
        weight = np.maximum(weight, x * x * (3.0 - 2.0 * x))
    return weight


def frame_times(n_frames: int, fps: float) -> np.ndarray:
    """The moment each frame shows: the middle of its 1/fps interval."""
    return (np.arange(n_frames) + 0.5) / float(fps)


def mouth_track(segments: list[Segment], n_frames: int, fps: float, table: np.ndarray) -> Track:
    """A Track driving the mouth FAPs from viseme segments, weighted by speech activity."""
    times = frame_times(n_frames, fps)
    track = Track.empty(n_frames)
    values = blend(segments, times, table)
    track.values[:, MOUTH_COLUMNS] = values[:, MOUTH_COLUMNS]
    track.weight[:, MOUTH_COLUMNS] = speech_activity(segments, times)[:, None]
    return track


def entry_segments(entries: list[VisemeEntry], fps: float) -> list[Segment]:
    """Segments (seconds) of a viseme script whose durations are frames at ``fps``."""
    out, frame = [], 0
    for e in entries:
        out.append(Segment(frame / fps, (frame + e.frames) / fps, e.viseme, e.name))
        frame += e.frames
    return out


class CoarticulationModule:
    """Mouth FAPs from a (hand-written) viseme script, blended by coarticulation."""

    def __init__(self, entries: list[VisemeEntry], table: np.ndarray | None = None):
        self.entries = list(entries)
        self.table = viseme_table() if table is None else table

    def n_frames(self, fps: float) -> int:
        return int(sum(e.frames for e in self.entries))

    def render(self, n_frames: int, fps: float, seed: int = 0) -> Track:
        return mouth_track(entry_segments(self.entries, fps), n_frames, fps, self.table)
