"""Lip-Sync module: speech .wav + transcript -> aligned phonemes -> MPEG-4 visemes -> mouth FAPs.

``LipSyncModule(sound, text, blending)`` for speech, ``CoarticulationModule(entries)`` for a viseme
script; ``align_files`` gives the phoneme timeline on its own. PocketSphinx is imported only when
an alignment actually runs.
"""

from ..errors import AudioError
from .align import TranscriptMismatchWarning, align_files
from .coarticulation import CoarticulationModule
from .module import LipSyncModule
from .timeline import Alignment, Phone

__all__ = ["LipSyncModule", "CoarticulationModule", "Alignment", "Phone", "align_files",
           "AudioError", "TranscriptMismatchWarning"]
