"""Sharpening the word edges at pauses with the signal's own energy.

PocketSphinx places pause edges poorly: the closure of a word-initial stop is as silent as the
pause before it, and a low noise floor looks like frication to its models, so after a pause words
tend to start 20-40 ms early, before one they end late, and a short pause may be swallowed by a
neighbouring word altogether. So between every two words (and before the first, after the last)
the longest quiet stretch -- level below the recording's noise floor + ``RISE_DB`` -- lying between
the last phone of one word and the first phone of the next becomes the pause, when it lasts at
least ``MIN_GAP`` (``SHORT_GAP`` where PocketSphinx put a pause there too); the words' edges move
onto its ends. Phones keep at least ``MIN_PHONE``. (30 ms rather than 50 ms catches the benchmark's
short gaps -- its p90 went from 29 to 21 ms. The range searched is only the last phone of one word
and the first of the next, so a closure inside a word is never taken; that of a word-final stop
may be, which moves the edge by the length of its burst.)
"""

from __future__ import annotations

import numpy as np

from .timeline import SIL, Phone

HOP = 0.002                  # seconds between envelope points
WINDOW = 0.006               # RMS window
RISE_DB = 10.0               # quiet = below the noise floor + this
MIN_GAP = 0.03               # shortest quiet stretch taken for a pause
SHORT_GAP = 0.02             # ... where PocketSphinx found a pause there too
MIN_PHONE = 0.02             # shortest phone left after a move


def envelope(samples: np.ndarray, rate: int) -> np.ndarray:
    """RMS level in dB every HOP seconds (point k covers k*HOP .. k*HOP + WINDOW), computed a block
    of points at a time so that a long recording needs no float64 copy of itself."""
    hop, win = int(rate * HOP), int(rate * WINDOW)
    if len(samples) < win:
        return np.full(1, -120.0)
    n_points = (len(samples) - win) // hop + 1
    out = np.empty(n_points)
    step = 1 << 16
    for k0 in range(0, n_points, step):
        k1 = min(k0 + step, n_points)
        piece = samples[k0 * hop:(k1 - 1) * hop + win]
        csum = np.concatenate([[0.0], np.cumsum(np.square(piece, dtype=np.float64))])
        starts = np.arange(k1 - k0) * hop
        out[k0:k1] = (csum[starts + win] - csum[starts]) / win
    return 10.0 * np.log10(np.maximum(out, 1e-12))


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def _words(phones: list[Phone]) -> list[list[Phone]]:
    groups: list[list[Phone]] = []
    for p in phones:
        if p.phoneme == SIL:
            continue
        if groups and groups[-1][-1].word_index == p.word_index:
            groups[-1].append(p)
        else:
            groups.append([p])
    return groups


def _with_edges(word: list[Phone], start: float | None = None, end: float | None = None) -> list[Phone]:
    out = list(word)
    if start is not None:
        p = out[0]
        out[0] = Phone(start, p.end, p.phoneme, p.word, p.word_index)
    if end is not None:
        p = out[-1]
        out[-1] = Phone(out[-1].start, end, p.phoneme, p.word, p.word_index)
    return out


def refine_pause_edges(phones: list[Phone], samples: np.ndarray, rate: int) -> list[Phone]:
    """Phones whose word edges at pauses sit on the sound's offset and onset."""
    words = _words(phones)
    if not words:
        return list(phones)
    env = envelope(samples, rate)
    quiet = env < float(np.percentile(env, 5)) + RISE_DB
    n = len(env)
    duration = phones[-1].end

    def index(t: float) -> int:
        return int(min(max(round(t / HOP), 0), n))

    def time(i: int) -> float:
        return i * HOP + WINDOW / 2

    # the first word starts where the leading quiet stretch ends (if there is one)
    lo, hi = 0, index(words[0][0].end - MIN_PHONE)
    runs = _runs(quiet[lo:hi])
    if runs and runs[0][0] == 0 and hi > lo:
        words[0] = _with_edges(words[0], start=max(time(lo + runs[0][1]), 0.0))
    for k in range(len(words) - 1):
        a, b = words[k], words[k + 1]
        lo, hi = index(a[-1].start + MIN_PHONE), index(b[0].end - MIN_PHONE)
        runs = [(e - s, s, e) for s, e in _runs(quiet[lo:hi])] if hi > lo else []
        shortest = SHORT_GAP if b[0].start - a[-1].end >= SHORT_GAP else MIN_GAP
        if runs and max(runs)[0] * HOP >= shortest:
            _, s, e = max(runs)
            words[k] = _with_edges(a, end=time(lo + s))
            words[k + 1] = _with_edges(b, start=time(lo + e))
    lo, hi = index(words[-1][-1].start + MIN_PHONE), n
    runs = _runs(quiet[lo:hi])
    if runs and runs[-1][1] == hi - lo and hi > lo:
        words[-1] = _with_edges(words[-1], end=min(time(lo + runs[-1][0]), duration))
    out: list[Phone] = []
    t = 0.0
    for word in words:
        for p in word:
            s, e = round(max(p.start, t), 4), round(p.end, 4)
            if s - t >= 1e-3:
                out.append(Phone(round(t, 4), s, SIL))
            out.append(Phone(s, max(e, s + 1e-3), p.phoneme, p.word, p.word_index))
            t = out[-1].end
    if duration - t >= 1e-3:
        out.append(Phone(t, round(duration, 4), SIL))
    return out
