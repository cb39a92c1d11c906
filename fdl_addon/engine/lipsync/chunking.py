"""Where a recording pauses: an energy voice-activity detector and the cuts for long recordings.

PocketSphinx's phone alignment keeps a back-pointer per state and frame, so its memory grows with
(words x frames); a recording is therefore aligned in blocks of a few seconds (``BLOCK``, at most
``MAX_CHUNK``) that end in the middle of pauses, where no word is split (see :mod:`.longform`). The
detector works on 10 ms frames with thresholds relative to the recording's own noise floor and peak
level, so it copes with digital silence (synthetic speech) and with a noisy room alike; loud
stretches shorter than ``MIN_SPEECH`` (clicks, lip smacks) do not count as speech.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

FRAME = 0.01               # seconds per analysis frame (PocketSphinx's frame rate too)
MIN_PAUSE = 0.15           # shorter quiet stretches are closures inside speech, not pauses
MIN_SPEECH = 0.04          # shorter loud stretches are clicks, not speech
DIGITAL_SILENCE = 1e-10    # mean-square power (-100 dBFS) below the quietest 16-bit recording
MAX_CHUNK = 20.0           # longest stretch aligned in one PocketSphinx pass
#: A block ends in the longest pause between these many seconds after its start where there is one
#: (a shorter block means fewer tokens to choose from and a cheaper phone pass; 5-12 s blocks
#: aligned the benchmark's ten minutes as well, 2-3 % slower).
BLOCK = (2.0, 6.0)
SHORTEST_BLOCK = 0.5       # ... else in one this short
LAST_BLOCK = 1.0           # the last block is at least this long
_BLOCK_SAMPLES = 1 << 20   # samples squared at a time (no float64 copy of a whole recording)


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

    @cached_property
    def pause_middles(self) -> tuple[np.ndarray, np.ndarray]:
        """Middles and lengths (seconds) of the pauses of at least MIN_PAUSE, in time order."""
        found = pauses(self)
        return (np.array([(a + b) / 2 for a, b in found]), np.array([b - a for a, b in found]))

    def has_pause(self, start: float, end: float) -> bool:
        """Whether the speech between two times pauses (silence before its first or after its last
        speech frame does not count)."""
        a, b = max(int(round(start / FRAME)), 0), max(int(round(end / FRAME)), 0)
        speech = np.flatnonzero(self.speech[a:b])
        return len(speech) > 0 and speech[-1] - speech[0] + 1 > len(speech)


def percentile(values: np.ndarray, q: float) -> float:
    """``np.percentile(values, q)`` (linear interpolation) by partial sorting: numpy's own imports
    its masked-array package on first use, a twentieth of a short line's alignment."""
    values = np.asarray(values, dtype=np.float64).ravel()
    at = q / 100.0 * (len(values) - 1)
    lo = int(np.floor(at))
    hi = min(lo + 1, len(values) - 1)
    part = np.partition(values, (lo, hi))
    return float(part[lo] + (at - lo) * (part[hi] - part[lo]))


def level_db(power: np.ndarray) -> np.ndarray:
    """Mean-square powers in dB full scale, with digital silence -- quieter than 16-bit audio can
    be (``DIGITAL_SILENCE``: what is left of exact zeros once the mean is taken off) -- as quiet as
    the recording's quietest sound. Lines joined with digital silence would otherwise put the noise
    floor far below the room tone the recording really has, which then looks like speech."""
    out = 10.0 * np.log10(np.maximum(power, 1e-12))
    silent = power < DIGITAL_SILENCE
    if silent.any() and not silent.all():
        out[silent] = percentile(out[~silent], 5)
    return out


def frame_energy(samples: np.ndarray, n: int) -> np.ndarray:
    """Mean square of each run of ``n`` samples (the tail that does not fill one is dropped),
    computed block by block in float64."""
    frames = len(samples) // n
    out = np.empty(frames)
    step = max(1, _BLOCK_SAMPLES // n)
    for f in range(0, frames, step):
        g = min(f + step, frames)
        out[f:g] = np.square(samples[f * n:g * n].reshape(g - f, n), dtype=np.float64).mean(axis=1)
    return out


def activity(samples: np.ndarray, rate: int) -> Activity:
    """Frame levels and a speech mask (threshold between the noise floor and the peak level)."""
    n = int(rate * FRAME)
    frames = len(samples) // n
    if frames == 0:
        return Activity(np.full(1, -120.0), np.zeros(1, dtype=bool))
    energy = frame_energy(samples, n)
    level = level_db(energy)
    floor = max(percentile(level, 5), -90.0)
    peak = percentile(level, 98)
    threshold = max(floor + 0.3 * (peak - floor), peak - 40.0)
    speech = _drop_blips(level > threshold, int(round(MIN_SPEECH / FRAME)))
    speech = _close_gaps(speech, int(MIN_PAUSE / FRAME))
    return Activity(level, speech)


def _runs(mask: np.ndarray, value: bool) -> list[tuple[int, int]]:
    """(start, end) frame ranges where ``mask == value``."""
    padded = np.concatenate([[False], mask == value, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def _drop_blips(speech: np.ndarray, shortest: int) -> np.ndarray:
    """Treat loud stretches shorter than ``shortest`` frames as quiet: clicks and lip smacks in a
    pause, which gap closing would otherwise join into a stretch of "speech"."""
    out = speech.copy()
    for a, b in _runs(speech, True):
        if b - a < shortest:
            out[a:b] = False
    return out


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


def next_block(act: Activity, start: float, duration: float, longest: float = MAX_CHUNK,
               shortest: float = BLOCK[0], target: float = BLOCK[1]) -> tuple[float, bool]:
    """Where the block beginning at ``start`` ends, and whether that is in a pause: the recording's
    end if it is within ``target`` seconds, else the middle of the longest pause giving a block of
    ``shortest`` .. ``target`` seconds, else of ``target`` .. ``longest``, else of ``SHORTEST_BLOCK``
    .. ``shortest`` seconds, else (unbroken speech) the quietest 10 ms of ``shortest`` .. twice
    ``target`` seconds."""
    target = min(target, longest)
    shortest = min(shortest, target / 2)
    if duration - start <= target:
        return duration, True
    middles, lengths = act.pause_middles
    last = duration - LAST_BLOCK                # no block that leaves a sliver of speech for the last
    for lo, hi in ((start + shortest, start + target), (start + target, start + longest),
                   (start + SHORTEST_BLOCK, start + shortest)):
        i, j = np.searchsorted(middles, lo, "left"), np.searchsorted(middles, min(hi, last), "right")
        if j > i:
            return round(float(middles[i + int(np.argmax(lengths[i:j]))]), 2), True
    a = int(round((start + shortest) / FRAME))
    b = min(int(round((start + min(2 * target, longest)) / FRAME)), int(round(last / FRAME)))
    if b <= a:
        return duration, True
    return round((a + int(np.argmin(act.level[a:b]))) * FRAME, 2), False


def audible(act: Activity, start: float, end: float, lead: float) -> tuple[float, float] | None:
    """[start, end] narrowed to its speech plus ``lead`` seconds either side (None: no speech)."""
    a, b = max(int(round(start / FRAME)), 0), max(int(round(end / FRAME)), 0)
    speech = np.flatnonzero(act.speech[a:b])
    if not len(speech):
        return None
    return max(start, (a + speech[0]) * FRAME - lead), min(end, (a + speech[-1] + 1) * FRAME + lead)
