"""The Lip-Sync module: a speech recording and its transcript -> a mouth Track (FapModule).

The paper's Lip Synchronisation Module (its section 3.1) with PocketSphinx in place of the CSLU
Toolkit: align once (cached per instance), map phonemes to visemes, then either blend with
coarticulation (default) or reproduce the paper's linear interpolation between viseme keys by going
through the same viseme script a user could save and edit. Either way the Track's ``override`` pins
the lips at every p/b/m (and the lower lip at every f/v), so an expression's open mouth cannot keep
them apart after synchronisation.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import FDLInputError
from ..storyboard import VisemeEntry
from ..track import Track
from ..visemes import VisemeModule, viseme_table
from .align import align_files
from .coarticulation import entry_segments, frame_times, lip_override, mouth_track
from .phonemes import Segment, viseme_segments
from .script import n_frames_for, viseme_entries
from .timeline import Alignment

BLENDINGS = ("coarticulation", "linear")


class LipSyncModule:
    """Mouth FAPs for speech: ``LipSyncModule(sound, text, blending="coarticulation")``; an
    ``alignment`` of the recording made beforehand is used instead of aligning again."""

    def __init__(self, sound: str | os.PathLike, text: str | os.PathLike, blending: str = "coarticulation",
                 table: np.ndarray | None = None, alignment: Alignment | None = None):
        if blending not in BLENDINGS:
            raise FDLInputError(f"unknown blending {blending!r} (use {' or '.join(map(repr, BLENDINGS))})")
        self.sound = Path(sound)
        self.text = Path(text)
        self.blending = blending
        self.table = viseme_table() if table is None else table
        self._alignment = alignment

    @property
    def alignment(self) -> Alignment:
        """The phoneme timeline (aligned on first use, then cached)."""
        if self._alignment is None:
            self._alignment = align_files(self.sound, self.text)
        return self._alignment

    @property
    def segments(self) -> list[Segment]:
        return viseme_segments(self.alignment.phones)

    def n_frames(self, fps: float) -> int:
        """The recording's length in frames at ``fps``, rounded up."""
        return n_frames_for(self.alignment.duration, fps)

    def viseme_script(self, fps: float) -> list[VisemeEntry]:
        """The viseme script of the recording, durations in frames at ``fps``."""
        return viseme_entries(self.segments, fps, self.n_frames(fps))

    def render(self, n_frames: int, fps: float, seed: int = 0) -> Track:
        if self.blending == "linear":
            own = self.n_frames(fps)
            script = self.viseme_script(fps)
            track = VisemeModule(script, self.table).render(own, fps, seed)
            track.override = lip_override(entry_segments(script, fps), frame_times(own, fps))
            return track.fitted(n_frames)
        return mouth_track(self.segments, n_frames, fps, self.table)
