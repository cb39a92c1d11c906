"""Hard lip constraints: p b m shut the lips, f v bring the lower lip to the upper teeth.

Both layers work on a constrained segment's *core* frames: the frames inside it, or the one frame
nearest its centre when it is shorter than a frame (a 20 ms /b/ still gets a frame).

- :func:`constrain` corrects the module's own coarticulated mouth: on the core frames the jaw and
  lip channels take the viseme's target exactly, the correction fading out over
  ``CONSTRAINT_FADE`` either side. Dominance blending alone leaves a short /b/ between open vowels
  ajar. Corrections are applied in segment order (where two fades overlap the later one wins), in
  passes of non-overlapping segments so that each pass is one array operation; finally every core
  frame gets its target exactly, a p/b/m over an f/v where the two meet.
- :func:`closure_override` is the Track's ``override``: after synchronisation has mixed in an
  expression's mouth, the lip FAPs move back to the module's own values, fully on the core frames
  and easing out over ``OVERRIDE_FADE`` either side (about three frames at 25 fps, so there is no
  pop). At a p/b/m that is every inner and outer lip FAP; at an f/v the lower lip only. A
  "surprise" or "joy" mouth therefore cannot hold the lips apart at a bilabial. The jaw is not
  pinned: in MPEG-4 ``open_jaw`` does not open the mouth, so closure needs only the lips, and the
  expression keeps its jaw.
"""

from __future__ import annotations

import numpy as np

from ..faps import NUM_FAPS, columns
from .phonemes import BILABIAL, LABIODENTAL

CONSTRAINT_FADE = 0.05           # seconds over which the module's own correction fades
OVERRIDE_FADE = 0.12             # seconds over which the pin on the final stream eases out
#: Inner and outer lip FAPs (upper: lower_t_*, lower: raise_b_*): all of them meet at a p/b/m.
LIP_FAPS = (4, 5, 8, 9, 10, 11, 51, 52, 55, 56, 57, 58)
LOWER_LIP_FAPS = (5, 10, 11, 52, 57, 58)
JAW_FAPS = (3, 14, 15, 18)
#: Columns the module's own correction sets to the viseme target.
CONSTRAINED_COLUMNS = columns(JAW_FAPS + LIP_FAPS)
PINNED_COLUMNS = {BILABIAL: columns(LIP_FAPS), LABIODENTAL: columns(LOWER_LIP_FAPS)}


def core_frames(starts: np.ndarray, ends: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first, last) core frame index of each segment [start, end): the frames whose times fall
    inside it, or the frame nearest its centre (the earlier on a tie) when none does."""
    n = len(times)
    lo = np.searchsorted(times, starts, "left")
    hi = np.searchsorted(times, ends, "left")
    centre = 0.5 * (starts + ends)
    if n == 1:
        nearest = np.zeros(len(starts), dtype=np.int64)
    else:
        k = np.clip(np.searchsorted(times, centre), 1, n - 1)
        nearest = np.where(np.abs(times[k - 1] - centre) <= np.abs(times[k] - centre), k - 1, k)
    empty = hi <= lo
    return np.where(empty, nearest, lo), np.where(empty, nearest, hi - 1)


def _windows(first: np.ndarray, last: np.ndarray, times: np.ndarray, fade: float):
    """Rows (segment, frame, weight) of each segment's cosine window: 1 on frames first..last,
    easing to 0 at ``fade`` seconds from them. Windows reach one frame past the fade (at weight 0)."""
    n = len(times)
    t0, t1 = times[first], times[last]
    lo = np.maximum(np.searchsorted(times, t0 - fade, "right") - 1, 0)
    hi = np.minimum(np.searchsorted(times, t1 + fade, "left") + 1, n)
    count = hi - lo
    seg = np.repeat(np.arange(len(first)), count)
    frame = lo[seg] + np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    t = times[frame]
    dist = np.maximum(t0[seg] - t, 0.0) + np.maximum(t - t1[seg], 0.0)
    weight = np.where(dist < fade, 0.5 + 0.5 * np.cos(np.pi * dist / fade), 0.0)
    weight[(frame >= first[seg]) & (frame <= last[seg])] = 1.0
    return seg, frame, weight, lo, hi


def _constrained(starts, ends, visemes, times):
    """The constrained segments and their core frames."""
    keep = np.flatnonzero(np.isin(visemes, (BILABIAL, LABIODENTAL)))
    first, last = core_frames(starts[keep], ends[keep], times)
    return keep, first, last


def constrain(values: np.ndarray, starts, ends, visemes, times: np.ndarray, table: np.ndarray) -> None:
    """Impose lip closure (p b m) and lip-teeth contact (f v) on ``values`` in place."""
    keep, first, last = _constrained(np.asarray(starts), np.asarray(ends), np.asarray(visemes), times)
    if not len(keep) or not len(times):
        return
    seg, frame, weight, lo, hi = _windows(first, last, times, CONSTRAINT_FADE)
    # A window overlapping the one before it must be applied after it: number the windows along
    # each run of overlapping ones (windows are in time order, so overlap is with the previous).
    index = np.arange(len(keep))
    fresh = np.concatenate([[True], lo[1:] >= hi[:-1]])
    passes = index - np.maximum.accumulate(np.where(fresh, index, 0))
    targets = table[np.asarray(visemes)[keep]][:, CONSTRAINED_COLUMNS]
    order = np.argsort(passes[seg], kind="stable")
    bounds = np.searchsorted(passes[seg][order], np.arange(passes.max() + 2))
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        rows = order[a:b]
        where = np.ix_(frame[rows], CONSTRAINED_COLUMNS)
        current = values[where]
        values[where] = current + weight[rows, None] * (targets[seg[rows]] - current)
    # A fade must not undo a neighbour's core: core frames get their target exactly, p b m last.
    core = weight == 1.0
    kinds = np.asarray(visemes)[keep][seg]
    for viseme in (LABIODENTAL, BILABIAL):
        rows = np.flatnonzero(core & (kinds == viseme))
        values[np.ix_(frame[rows], CONSTRAINED_COLUMNS)] = targets[seg[rows]]


def closure_override(starts, ends, visemes, times: np.ndarray) -> np.ndarray:
    """(len(times), 68) override weights pinning the lips at p/b/m and the lower lip at f/v."""
    starts, ends, visemes = np.asarray(starts), np.asarray(ends), np.asarray(visemes)
    override = np.zeros((len(times), NUM_FAPS))
    keep, first, last = _constrained(starts, ends, visemes, times)
    if not len(keep) or not len(times):
        return override
    seg, frame, weight, _, _ = _windows(first, last, times, OVERRIDE_FADE)
    for viseme, cols in PINNED_COLUMNS.items():
        rows = visemes[keep][seg] == viseme
        pin = np.zeros(len(times))
        np.maximum.at(pin, frame[rows], weight[rows])
        override[:, cols] = np.maximum(override[:, cols], pin[:, None])
    return override
