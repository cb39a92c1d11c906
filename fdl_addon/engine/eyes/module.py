"""The Eye Behaviour module: an eye storyboard rendered as a :class:`~fdl_addon.engine.track.Track`.

Built on :class:`EyeGenerator`: the entries play one after another; after the storyboard ends the
eyes, lids and head return to rest and the eye FAPs get weight 0 (synchronisation treats them as
undriven), while the head weight ramps out as the head settles.
"""

from __future__ import annotations

import numpy as np

from ..storyboard import EyeEntry
from ..track import Track
from .behaviours import behaviour_params
from .generator import EyeFrames, EyeGenerator


class EyeModule:
    """FapModule for ``eyes = {...}``; ``talking``: the scene has speech (base mode, blink rate)."""

    def __init__(self, entries: list[EyeEntry], talking: bool = False):
        self.entries = list(entries)
        self.talking = talking
        for entry in self.entries:
            behaviour_params(entry, talking)          # bad entries fail here, naming the entry

    def n_frames(self, fps: float) -> int:
        return sum(e.frames for e in self.entries)

    def frames(self, n_frames: int, fps: float, seed: int) -> tuple[EyeFrames, int]:
        """The generated frames and how many of them the storyboard covers."""
        gen = EyeGenerator(fps, seed, self.talking)
        parts, left = [], int(n_frames)
        for entry in self.entries:
            if left <= 0:
                break
            k = min(entry.frames, left)
            parts.append(gen.generate(entry, k))
            left -= k
        covered = int(n_frames) - left
        if left > 0:
            parts.append(gen.rest(left))
        return EyeFrames.concat(parts), covered

    def render(self, n_frames: int, fps: float, seed: int) -> Track:
        frames, covered = self.frames(n_frames, fps, seed)
        driven = np.arange(frames.n_frames) < covered
        frames.blink[~driven] = 0.0
        return frames.to_track(driven.astype(np.float64))
