"""Lip-Sync module: speech (+ transcript) -> aligned phonemes -> MPEG-4 visemes -> mouth FAPs.

``LipSyncModule(sound, text, blending)`` for speech, ``CoarticulationModule(entries)`` for a viseme
script; ``Aligner().align(speech, transcript)`` (many lines, one loaded model) and ``align_files``
give the phoneme timeline on its own, ``read_timing`` reads one made by another tool. Names are
imported on first use, so a scene with a viseme script never loads the aligner, and PocketSphinx
is imported only when an alignment actually runs.
"""

from importlib import import_module

_WHERE = {
    "LipSyncModule": ".module", "CoarticulationModule": ".coarticulation", "Alignment": ".timeline",
    "Phone": ".timeline", "align_files": ".align", "Aligner": ".align", "read_timing": ".timing",
    "TranscriptMismatchWarning": ".align",
    "AudioError": "..errors",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(_WHERE[name], __name__), name)
    globals()[name] = value
    return value
