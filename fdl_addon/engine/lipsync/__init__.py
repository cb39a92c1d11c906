"""Lip-Sync module: speech (+ transcript) -> aligned phonemes -> MPEG-4 visemes -> mouth FAPs.

``LipSyncModule(sound, text, blending)`` for speech, ``CoarticulationModule(entries)`` for a viseme
script; ``Aligner().align(speech, transcript)`` (many lines, one loaded model) and ``align_files``
give the phoneme timeline on its own, ``read_timing`` reads one made by another tool. Names are
imported on first use, so a scene with a viseme script never loads the aligner, and PocketSphinx
is imported only when an alignment actually runs.
"""

from ..lazy import first_use

_WHERE = {
    "LipSyncModule": ".module", "CoarticulationModule": ".coarticulation", "Alignment": ".timeline",
    "Phone": ".timeline", "align_files": ".align", "Aligner": ".align", "read_timing": ".timing",
    "TranscriptMismatchWarning": ".align",
    "AudioError": "..errors",
}

__all__ = sorted(_WHERE)

__getattr__ = first_use(__name__, _WHERE, globals())
