"""Lip-Sync module: speech .wav + transcript -> aligned phonemes -> MPEG-4 visemes -> mouth FAPs.

``LipSyncModule(sound, text, blending)`` for speech, ``CoarticulationModule(entries)`` for a viseme
script; ``align_files`` gives the phoneme timeline on its own. Names are imported on first use, so
a scene with a viseme script never loads the aligner, and PocketSphinx is imported only when an
alignment actually runs.
"""

from importlib import import_module

_WHERE = {
    "LipSyncModule": ".module", "CoarticulationModule": ".coarticulation", "Alignment": ".timeline",
    "Phone": ".timeline", "align_files": ".align", "TranscriptMismatchWarning": ".align",
    "AudioError": "..errors",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(_WHERE[name], __name__), name)
    globals()[name] = value
    return value
