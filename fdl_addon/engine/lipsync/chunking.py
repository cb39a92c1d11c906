"""Where a recording pauses: an energy voice-activity detector and the cuts for long recordings.

PocketSphinx's phone alignment keeps a back-pointer per state and frame, so its memory grows with
(words x frames); a ten-minute file is therefore aligned in chunks of at most ``MAX_CHUNK``
seconds that end in the middle of pauses, where no word is split. The detector works on 10 ms frames
with thresholds relative to the recording's own noise floor and peak level, so it copes with
digital silence (synthetic speech) and with a noisy room alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FRAME = 0.01               # seconds per analysis frame (PocketSphinx's frame rate too)
MIN_PAUSE = 0.15           # shorter quiet stretches are closures inside speech, not pauses
MAX_CHUNK = 20.0           # longest stretch aligned in one PocketSphinx pass
MIN_CHUNK = 6.0


@dataclass(frozen=True)
class Activity:
    """Per-frame levels and the speech/non-speech decision of a recording."""

    level: np.ndarray      # dB full scale per 10 ms frame
    speech: np.ndarray     # bool per frame

    @property
    def duration(self) -> float:
        return len(self.level) * FRAME

    def speech_between(self, start: float, end: float) -> float:
        """Seconds of speech between two times."""
        a, b = int(round(start / FRAME)), int(round(end / FRAME))
        return float(self.speech[max(a, 0):max(b, 0)].sum()) * FRAME


def activity(samples: np.ndarray, rate: int) -> Activity:
    """Frame levels and a speech mask (threshold between the noise floor and the peak level)."""
    n = int(rate * FRAME)
    frames = len(samples) // n
    if frames == 0:
        return Activity(np.full(1, -120.0), np.zeros(1, dtype=bool))
    energy = np.square(samples[:frames * n].reshape(frames, n), dtype=np.float64).mean(axis=1)
    level = 10.0 * np.log10(np.maximum(energy, 1e-12))
    floor = max(float(np.percentile(level, 5)), -90.0)
    peak = float(np.percentile(level, 98))
    threshold = max(floor + 0.3 * (peak - floor), peak - 40.0)
    speech = level > threshold
    speech = _close_gaps(speech, int(MIN_PAUSE / FRAME))
    return Activity(level, speech)


def _runs(mask: np.ndarray, value: bool) -> list[tuple[int, int]]:
    """(start, end) frame ranges where ``mask == value``."""
    padded = np.concatenate([[False], mask == value, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def _close_gaps(speech: np.ndarray, shortest: int) -> np.ndarray:
    """Treat quiet stretches shorter than ``shortest`` frames inside speech as speech."""
    out = speech.copy()
    for a, b in _runs(speech, False):
        if b - a < shortest and a > 0 and b < len(speech):
            out[a:b] = True
    return out


def pauses(act: Activity, shortest: float = MIN_PAUSE) -> list[tuple[float, float]]:
    """(start, end) seconds of quiet stretches at least ``shortest`` long."""
    return [(a * FRAME, b * FRAME) for a, b in _runs(act.speech, False) if (b - a) * FRAME >= shortest]


def next_cut(act: Activity, start: float, duration: float, longest: float = MAX_CHUNK,
             shortest: float = MIN_CHUNK) -> float:
    """Where the chunk beginning at ``start`` should end: the recording's end if it is near,
    else the middle of the longest pause giving a chunk of ``shortest``..``longest`` seconds (with
    no pause there, the quietest 10 ms frame of that window)."""
    if duration - start <= longest:
        return duration
    lo, hi = start + shortest, start + longest
    inside = [(b - a, (a + b) / 2) for a, b in pauses(act) if lo <= (a + b) / 2 <= hi]
    if inside:
        return round(max(inside)[1], 2)
    a, b = int(lo / FRAME), min(int(hi / FRAME), len(act.level))
    return round((a + int(np.argmin(act.level[a:b]))) * FRAME, 2) if b > a else hi
