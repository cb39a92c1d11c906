"""The Facial Expression module: an emotional database of FAP sets and storyboard playback.

The database (``data/expressions.json`` plus any ``FDL.expressionDatabase`` files) maps names to
FAP sets. An expression storyboard plays its entries in sequence; each entry is its FAP set times
its intensity, and consecutive entries cross-fade with a smoothstep ease, as does the first entry
from the neutral face and the last one back to it, so the face never steps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .fapdata import DATA_DIR, load_fapsets
from .faps import NUM_FAPS
from .storyboard import ExpressionEntry
from .track import Track

#: Longest cross-fade between two entries, in seconds (shorter entries fade over half their length).
TRANSITION_SECONDS = 0.4


class ExpressionDatabase:
    """Named FAP sets; later files override earlier ones."""

    def __init__(self, sets: dict[str, np.ndarray]):
        self._sets = dict(sets)

    @classmethod
    def load(cls, extra_files: list[Path] = ()) -> ExpressionDatabase:
        sets = load_fapsets(DATA_DIR / "expressions.json", "expressions")
        for path in extra_files:
            sets.update(load_fapsets(path, "expressions"))
        return cls(sets)

    def updated(self, sets: dict[str, np.ndarray]) -> ExpressionDatabase:
        """This database with ``sets`` added or replacing entries of the same name."""
        return ExpressionDatabase({**self._sets, **sets})

    def names(self) -> list[str]:
        return sorted(self._sets)

    def __contains__(self, name: str) -> bool:
        return name in self._sets

    def vector(self, name: str) -> np.ndarray:
        """The 68 FAP values of expression ``name``."""
        return self._sets[name].copy()


def smoothstep(u: np.ndarray) -> np.ndarray:
    """0 -> 1 ease with zero slope at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


class ExpressionModule:
    """Plays an expression storyboard from the emotional database."""

    def __init__(self, entries: list[ExpressionEntry], database: ExpressionDatabase | None = None):
        self.entries = entries
        self.database = database or ExpressionDatabase.load()

    def n_frames(self, fps: float) -> int:
        return int(sum(e.frames for e in self.entries))

    def render(self, n_frames: int, fps: float, seed: int = 0) -> Track:
        track = Track.empty(n_frames)
        if not self.entries or n_frames == 0:
            return track
        poses = np.array([self.database.vector(e.name) * e.intensity for e in self.entries])
        poses = np.vstack([np.zeros(NUM_FAPS), poses, np.zeros(NUM_FAPS)])   # neutral on both ends
        durations = np.array([e.frames for e in self.entries], dtype=np.float64)
        bounds = np.concatenate([[0.0], np.cumsum(durations)])              # entry k spans bounds[k:k+2]
        # Half-width of the cross-fade at each boundary: limited by the entries on both sides.
        longest = TRANSITION_SECONDS * fps / 2.0
        left = np.concatenate([[np.inf], durations])
        right = np.concatenate([durations, [np.inf]])
        half = np.minimum(longest, np.minimum(left, right) / 2.0)
        t = np.arange(n_frames, dtype=np.float64) + 0.5
        j = np.clip(np.searchsorted(bounds, t), 1, len(bounds) - 1)
        nearest = np.where(t - bounds[j - 1] < bounds[j] - t, j - 1, j)     # boundary each frame fades at
        b = bounds[nearest]
        h = half[nearest]
        # The first and last boundaries fade one-sidedly, inside the storyboard.
        centre = np.where(nearest == 0, b + h, np.where(nearest == len(bounds) - 1, b - h, b))
        s = smoothstep((t - (centre - h)) / np.maximum(2 * h, 1e-9))
        before, after = poses[nearest], poses[nearest + 1]
        values = before + (after - before) * s[:, None]
        end = bounds[-1]
        values[t > end] = 0.0
        track.values[:] = values
        used = np.any(poses != 0, axis=0)
        track.weight[:, used] = 1.0
        track.weight[t > end] = 0.0
        return track
